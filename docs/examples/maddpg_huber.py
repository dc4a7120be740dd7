"""An algorithm added without editing the framework: MADDPG with Huber critic losses.

Three pieces (docs/guides/add-an-algorithm.md): the loss (a subclass of the framework's
``MADDPGLoss`` that changes its one TD-loss method), the config (a dataclass of its options'
types and ``conf/algo/maddpg_huber.yaml`` beside this file with their values), and one
registry entry. Train it from the repository root::

    python -m uavmec.train algo=maddpg_huber imports=[docs/examples/maddpg_huber.py] \\
        'hydra.searchpath=[file://docs/examples/conf]' profile=smoke

The Huber loss (quadratic within ``huber_delta`` of the target, linear beyond) bounds the
critics' gradient per TD error, a common remedy for early, large TD errors (Mnih et al. 2015).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from uavmec.objectives.common import agent_sum_of_means
from uavmec.objectives.maddpg import MADDPGLoss
from uavmec.training.config import MADDPGConfig, register_algorithm

YAML = Path(__file__).resolve().parent / "conf" / "algo" / "maddpg_huber.yaml"


@dataclass
class MADDPGHuberConfig(MADDPGConfig):
    """MADDPG's options and the Huber threshold (TD-error units: reward units)."""

    huber_delta: float = 1.0


class MADDPGHuberLoss(MADDPGLoss):
    """MADDPG whose critics minimise ``Σ_i mean_N huber_δ(Q_i − y_i)``."""

    huber_delta: float = 1.0

    def td_loss(self, q: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        per_row = torch.nn.functional.huber_loss(q, target.detach(), reduction="none",
                                                 delta=self.huber_delta)
        return agent_sum_of_means(per_row)


def build(env_cfg, net, hp, common):
    """The registry's ``build``: the loss from every option ``hp``; no federation."""
    loss = MADDPGHuberLoss.from_config(env_cfg, net=net, gamma=hp["gamma"], device=hp["device"],
                                       **common)
    loss.huber_delta = float(hp["huber_delta"])
    return loss, None


register_algorithm("maddpg_huber", MADDPGHuberConfig, build=build, yaml=YAML)
