"""Potential-based reward shaping for the trajectory (Ng, Harada & Russell 1999).

A training option, off by default (SPEC §10b; docs/configuration.md): the agents learn
from r + F with F = γ·Φ(s') − Φ(s), where Φ depends on the state only. Such an F
leaves the optimal policy of the γ-discounted problem unchanged (Ng et al. 1999,
Thm. 1) and the AoI metrics are not rewards, so no reported number changes
meaning; what it changes is that a move's effect on Φ arrives in the *same* slot,
where a critic can see it, instead of through ages many slots later.

``coverage``: Φ(s) = −κ · mean_k min_m d_km / r_max, the mean horizontal distance
of each device to its nearest UAV in coverage radii, times κ = ``learning.shaping_scale``.
Its maximisers are k-medians positions over the devices, which is where the
`static` heuristic hovers.

The env knows nothing of it: :class:`CoverageShaping` is a TorchRL ``Transform`` of the
training env (:func:`with_shaping`, from ``learning.shaping``), evaluation never shapes.
:func:`shaping_reward` is the physics-free reference it calls.
"""

from __future__ import annotations

from tensordict import TensorDictBase
from torch import Tensor
from torchrl.envs import EnvBase
from torchrl.envs.transforms import Transform

from uavmec.physics import horizontal_distance

__all__ = ["SHAPINGS", "CoverageShaping", "coverage_potential", "shaping_reward",
           "with_shaping"]

SHAPINGS = ("none", "coverage")
"""Valid values of ``learning.shaping``."""
REWARD_KEYS = (("uav", "reward"), ("bs", "reward"))
"""The rewards F is added to: every agent's."""


def coverage_potential(uav_xy: Tensor, dev_xy: Tensor, *, scale: float, radius_m: float) -> Tensor:
    """Φ(s) = −scale · mean_k min_m ‖u_m − x_k‖ / radius_m: ``[*B]`` (reward units).

    Args:
        uav_xy: ``[*B, M, 2]`` UAV positions (m).
        dev_xy: ``[*B, K, 2]`` device positions (m).
        scale: κ ≥ 0, reward units per coverage radius of mean distance.
        radius_m: coverage radius r_max (m), the distance unit.
    """
    nearest = horizontal_distance(uav_xy, dev_xy).amin(-2)  # [*B, K]
    return -scale * nearest.mean(-1) / radius_m


def shaping_reward(uav_xy: Tensor, dev_xy: Tensor, next_uav_xy: Tensor, next_dev_xy: Tensor, *,
                   scale: float, radius_m: float, gamma: float) -> Tensor:
    """F = γ·Φ(s') − Φ(s): ``[*B]``, added to every agent's reward of the slot s → s'."""
    before = coverage_potential(uav_xy, dev_xy, scale=scale, radius_m=radius_m)
    after = coverage_potential(next_uav_xy, next_dev_xy, scale=scale, radius_m=radius_m)
    return gamma * after - before


class CoverageShaping(Transform):
    """Adds F = γΦ(s') − Φ(s) of the ``coverage`` potential to every agent's reward of a step.

    Reads the positions the env reports, ``("info", "uav_pos")`` and ``("info", "dev_pos")``,
    of the step's input (s) and output (s'); adds F ``[*B]`` to ``("uav", "reward")``
    ``[*B, M, 1]`` and ``("bs", "reward")`` ``[*B, 1, 1]``. Nothing else changes: no AoI, no
    observation, no spec.

    Args:
        scale: κ ≥ 0 (``learning.shaping_scale``).
        radius_m: the env's coverage radius r_max (m).
        gamma: γ of F, the learner's discount (``learning.gamma``), so the optimal policy is kept.

    Examples:
        >>> import uavmec
        >>> env = with_shaping(uavmec.make_env(batch_size=(2,), seed=0), "coverage",
        ...                    scale=1.0, gamma=0.99)
        >>> env.rollout(3)["next", "uav", "reward"].shape
        torch.Size([2, 3, 5, 1])
    """

    def __init__(self, *, scale: float, radius_m: float, gamma: float) -> None:
        super().__init__(in_keys=[], out_keys=[])
        self.scale, self.radius_m, self.gamma = float(scale), float(radius_m), float(gamma)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase
              ) -> TensorDictBase:
        f = shaping_reward(tensordict.get(("info", "uav_pos")), tensordict.get(("info", "dev_pos")),
                           next_tensordict.get(("info", "uav_pos")),
                           next_tensordict.get(("info", "dev_pos")),
                           scale=self.scale, radius_m=self.radius_m, gamma=self.gamma)
        for key in REWARD_KEYS:
            next_tensordict.set(key, next_tensordict.get(key) + f[..., None, None])
        return next_tensordict


def with_shaping(env: EnvBase, shaping: str, *, scale: float, gamma: float) -> EnvBase:
    """``env`` itself for ``shaping="none"``, else ``env`` with :class:`CoverageShaping`
    appended (to its transforms, if it has some)."""
    if shaping == "none":
        return env
    if shaping != "coverage":
        raise ValueError(f"unknown shaping {shaping!r}; choices: {', '.join(SHAPINGS)}")
    return env.append_transform(CoverageShaping(scale=scale, radius_m=env.cfg.coverage_radius_m,
                                                gamma=gamma))
