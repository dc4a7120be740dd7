"""A heuristic prior exposed as an observation entry (SPEC §10b, residual policy learning).

:class:`HeuristicPrior` is a TorchRL ``Transform`` appended to the env: after
every reset and step it runs a heuristic of :mod:`uavmec.policies.heuristics` on
what that heuristic reads (the ``("info", …)`` entries) and writes its actions to
``("uav","prior_action")`` ``[*B, M, A_U]`` and ``("bs","prior_action")``
``[*B, 1, A_B]``. Being observation entries, they are carried by ``step_mdp`` and
stored with every transition, at the root and under ``"next"``, so a residual
actor ``a = clip(a_prior + β·tanh(f(o)), −1, 1)`` and its target network can be
evaluated on any replayed transition. The env itself knows nothing of priors.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.transforms import Transform

from uavmec.env.config import EnvConfig
from uavmec.policies.heuristics import ObservedGreedyPolicy, ObservedStaticPolicy

PRIORS: dict[str, type] = {"greedy": ObservedGreedyPolicy, "static": ObservedStaticPolicy}
"""The prior of each ``learning.prior`` name (``none`` = no prior): the heuristic's
observation-only twin, never the privileged heuristic itself."""

UAV_PRIOR = ("uav", "prior_action")
BS_PRIOR = ("bs", "prior_action")


class HeuristicPrior(Transform):
    """Writes a heuristic's actions as ``(group, "prior_action")`` observation entries.

    Args:
        cfg: the environment config (sizes, max step).
        name: a key of :data:`PRIORS`.

    Examples:
        >>> import uavmec
        >>> env = with_prior(uavmec.make_env(batch_size=(2,), seed=0), "greedy")
        >>> env.reset()["uav", "prior_action"].shape
        torch.Size([2, 5, 22])
    """

    def __init__(self, cfg: EnvConfig, name: str = "greedy") -> None:
        if name not in PRIORS:
            raise ValueError(f"unknown prior {name!r}; choices: none, {', '.join(sorted(PRIORS))}")
        super().__init__(in_keys=[], out_keys=[UAV_PRIOR, BS_PRIOR])
        self.cfg = cfg
        self.name = name
        self.heuristic = PRIORS[name](cfg)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        scratch = next_tensordict.select(*self.heuristic.in_keys)
        self.heuristic(scratch)
        next_tensordict.set(UAV_PRIOR, scratch.get(("uav", "action")))
        next_tensordict.set(BS_PRIOR, scratch.get(("bs", "action")))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
               ) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        c = self.cfg
        for group, dim in (("uav", c.uav_action_dim), ("bs", c.bs_action_dim)):
            sub = observation_spec[group]
            sub["prior_action"] = Bounded(-1.0, 1.0, shape=(*sub.shape, dim),
                                          dtype=torch.float32, device=sub.device)
        return observation_spec


def with_prior(env: EnvBase, prior: str) -> EnvBase:
    """``env`` itself for ``prior="none"``, else ``TransformedEnv(env, HeuristicPrior(...))``."""
    if prior in (None, "none"):
        return env
    return TransformedEnv(env, HeuristicPrior(env.cfg, prior))
