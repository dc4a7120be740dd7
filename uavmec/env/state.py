"""The environment's internal state: one tensor per quantity, batch dims first.

Kept as a plain dataclass of tensors so that reset masks, device moves and
checkpoints are one-liners (:meth:`EnvState.where`, :meth:`EnvState.to`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch
from torch import Tensor

STAGE_UPLOAD, STAGE_UAV_COMPUTE, STAGE_FORWARD, STAGE_BS_COMPUTE = 0, 1, 2, 3


@dataclass
class EnvState:
    """State of ``*B`` environments with M UAVs, K devices, L hop-2 subcarriers.

    Attributes:
        t: ``[*B]`` long, the next slot to simulate.
        uav_xy: ``[*B, M, 2]`` UAV positions (m).
        uav_vel: ``[*B, M, 2]`` last displacement / max_step (unitless).
        dev_xy: ``[*B, K, 2]`` device positions (m).
        stage: ``[*B, K]`` long, stage of each device's task in flight (0..3).
        remaining: ``[*B, K]`` work left in the current stage (bits or cycles).
        entry_work: ``[*B, K]`` work the task entered its current stage with.
        entry_slot: ``[*B, K]`` long, slot in which the task entered its stage (FIFO key).
        owner: ``[*B, K]`` long, UAV holding / locked to the task, −1 if none.
        data_bits: ``[*B, K]`` D_k (bits); cycles: ``[*B, K]`` C_k (cycles).
        gen_slot: ``[*B, K]`` long, generation slot of the task in flight.
        upload_gen: ``[*B, K]`` long, u_k: generation slot of the freshest uploaded task.
        deliver_gen: ``[*B, K]`` long, b_k: generation slot of the freshest delivered task.
        hop2_gain: ``[*B, M, L]`` |h|² of the last simulated slot.
        hop2_interference: ``[*B, M, L]`` SIC interference (W) of the last slot.
    """

    t: Tensor
    uav_xy: Tensor
    uav_vel: Tensor
    dev_xy: Tensor
    stage: Tensor
    remaining: Tensor
    entry_work: Tensor
    entry_slot: Tensor
    owner: Tensor
    data_bits: Tensor
    cycles: Tensor
    gen_slot: Tensor
    upload_gen: Tensor
    deliver_gen: Tensor
    hop2_gain: Tensor
    hop2_interference: Tensor

    def where(self, mask: Tensor, other: "EnvState") -> "EnvState":
        """``other`` where ``mask [*B]`` is True, ``self`` elsewhere."""
        out = {}
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            m = mask.reshape(mask.shape + (1,) * (a.dim() - mask.dim()))
            out[f.name] = torch.where(m, b, a)
        return EnvState(**out)

    def to(self, device: torch.device | str) -> "EnvState":
        return EnvState(**{f.name: getattr(self, f.name).to(device)
                           for f in dataclasses.fields(self)})

    def as_dict(self) -> dict[str, Tensor]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
