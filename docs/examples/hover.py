"""A heuristic added without editing the framework: the UAVs hover, the rest as greedy.

Two pieces (docs/guides/add-an-algorithm.md): a class derived from ``HeuristicPolicy`` and one
registry entry (:func:`uavmec.policies.register_heuristic`); ``conf/algo/hover.yaml`` beside
this file (``name: hover``) makes it a sweep ``algo``. Evaluate or sweep it from the repository
root::

    python -m uavmec.evaluate policy=hover imports=[docs/examples/hover.py]
    python -m uavmec.sweep -m algo=hover,greedy seed=0,1 imports=[docs/examples/hover.py] \\
        'hydra.searchpath=[file://docs/examples/conf]'
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from uavmec.policies import HeuristicPolicy, register_heuristic
from uavmec.policies.heuristics import BS_ACTION, UAV_ACTION


class HoverPolicy(HeuristicPolicy):
    """UAVs hover where they are (move 0); hop-1 scores, power, CPU and the BS as greedy."""

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        uav_xy = td.get(("info", "uav_pos"))  # [*B, M, 2] m
        uav, bs = self._fixed_parts(td, torch.zeros_like(uav_xy))
        td.set(UAV_ACTION, uav)
        td.set(BS_ACTION, bs)
        return td


register_heuristic("hover", HoverPolicy)
