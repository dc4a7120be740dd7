"""Pure, batched physics of the two-hop UAV-MEC model (SPEC §1, §4–§7).

Each function can be read next to its SPEC section; all accept any leading
batch dims and run on any torch device.
"""

from uavmec.physics.compute import bs_cpu_shares, fifo_service
from uavmec.physics.geometry import displacement, horizontal_distance, move_uavs, nearest_uav
from uavmec.physics.hop1 import hop1_match, hop1_rates, los_gain
from uavmec.physics.hop2 import (allocate_subcarriers, channel_gain, hop2_rates, sic_interference,
                                 split_power, uav_bs_distance)

__all__ = [
    "allocate_subcarriers", "bs_cpu_shares", "channel_gain", "displacement",
    "fifo_service", "hop1_match", "hop1_rates", "hop2_rates", "horizontal_distance", "los_gain", "move_uavs",
    "nearest_uav", "sic_interference", "split_power", "uav_bs_distance",
]
