"""A plain-PyTorch FRL update: a test oracle and the speed baseline of ``bench_learner.py``.

The same math as :class:`uavmec.training.learner.Learner` around
:class:`uavmec.objectives.FRLLoss` with ``make_learner("frl", ...)``'s defaults
(MLP actors and critics, twin global critics, local critics, TD(0), target smoothing,
policy delay 2, soft updates after each actor step, a federation round every 10
actor steps), written the way a careful researcher would write it without a
framework:

* every per-agent network is a stack of weights ``[n, in, out]`` run by
  ``torch.baddbmm`` (all M UAVs at once; both twin global critics at once);
* the target actions are computed once per critic step and shared by the global
  (smoothed) and local (unsmoothed) targets;
* fused Adam (``torch.optim.Adam(fused=True)``) and one ``torch._foreach_lerp_`` for
  all soft updates.

It has no TensorDict inside, no reward centring, n-step returns, priors, gradient
clipping or other SPEC §10b options: it is a reference for the default learner only.
:meth:`ReferenceFRL.from_loss` copies the weights of an ``FRLLoss``, so the two can
be compared on one batch (``tests/test_reference_learner.py``: losses and gradients
agree to 1e-5). ``experiments/bench_learner.py --reference`` times this same module (loaded
from ``tests/`` by path), so the baseline it measures is the one these tests check.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torch import Tensor

Layers = list[tuple[Tensor, Tensor]]
"""An MLP as ``[(W [n, in, out], b [n, 1, out]), ...]`` for ``n`` stacked copies."""


def layers_of(params: TensorDictBase, *, input_major: bool) -> Layers:
    """``(W, b)`` pairs, in layer order, from a loss's stacked parameters.

    Every linear layer of the project's networks is a weight followed by a bias ``[n, out]``,
    stacked on a leading dim ``n``. The weight is ``[n, in, out]`` in a ``StackedMLP``
    (``input_major``: the actors and the local critics) and ``[n, out, in]`` (``nn.Linear``
    layout) in the global critics' torchrl MLPs. Returned as ``[n, in, out]`` and
    ``[n, 1, out]``, cloned (the reference owns its tensors).
    """
    leaves = [leaf.detach() for leaf in params.values(include_nested=True, leaves_only=True)]
    if len(leaves) % 2:
        raise ValueError(f"expected (weight, bias) pairs, got {len(leaves)} leaves")
    out = []
    for w, b in zip(leaves[0::2], leaves[1::2]):
        out_dim = 2 if input_major else 1
        if w.ndim != 3 or b.ndim != 2 or (w.shape[0], w.shape[out_dim]) != b.shape:
            raise ValueError(f"not a stacked linear layer: {tuple(w.shape)}, {tuple(b.shape)}")
        w = w if input_major else w.transpose(1, 2)
        out.append((w.clone(memory_format=torch.contiguous_format), b.unsqueeze(1).clone()))
    return out


def mlp(layers: Layers, x: Tensor) -> Tensor:
    """ReLU MLP with a linear output on ``x [n, B, in]`` -> ``[n, B, out]``."""
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        x = torch.baddbmm(b, x, w)
        if i < last:
            x = torch.relu(x)
    return x


def _detached(layers: Layers, first: int | None = None) -> Layers:
    return [(w[:first].detach(), b[:first].detach()) for w, b in layers]


class ReferenceFRL:
    """The FRL update on plain tensors (module docstring).

    Args:
        uav_actor, bs_actor, global_critics, uav_local, bs_local: layers (:data:`Layers`)
            with ``n`` = M, 1, 2 (twins), M and 1.
        gamma, tau, critic_lr, actor_lr, policy_noise, noise_clip, policy_delay,
        federation_every, federation_weight: as ``make_learner("frl", ...)``.
    """

    def __init__(self, *, uav_actor: Layers, bs_actor: Layers, global_critics: Layers,
                 uav_local: Layers, bs_local: Layers, gamma: float = 0.99, tau: float = 5e-4,
                 critic_lr: float = 1e-3, actor_lr: float = 1e-4, policy_noise: float = 0.2,
                 noise_clip: float = 0.5, policy_delay: int = 2, federation_every: int = 10,
                 federation_weight: float = 0.5) -> None:
        self.nets = {"uav_actor": uav_actor, "bs_actor": bs_actor,
                     "global": global_critics, "uav_local": uav_local, "bs_local": bs_local}
        self.targets = {name: [(w.clone(), b.clone()) for w, b in layers]
                        for name, layers in self.nets.items()}
        for layers in self.nets.values():
            for w, b in layers:
                w.requires_grad_(True)
                b.requires_grad_(True)
        self.gamma, self.tau = float(gamma), float(tau)
        self.policy_noise, self.noise_clip = float(policy_noise), float(noise_clip)
        self.policy_delay, self.federation_every = policy_delay, federation_every
        m = uav_actor[0][0].shape[0]
        off = (1.0 - federation_weight) / max(m - 1, 1)
        self.omega = torch.full((m, m), off).fill_diagonal_(federation_weight)
        critic = [t for name in ("global", "uav_local", "bs_local")
                  for wb in self.nets[name] for t in wb]
        actor = [t for name in ("uav_actor", "bs_actor") for wb in self.nets[name] for t in wb]
        self.critic_optim = torch.optim.Adam(critic, lr=critic_lr, fused=True)
        self.actor_optim = torch.optim.Adam(actor, lr=actor_lr, fused=True)
        self._online = [t for layers in self.nets.values() for wb in layers for t in wb]
        self._target = [t for layers in self.targets.values() for wb in layers for t in wb]
        self.critic_updates = 0
        self.actor_updates = 0

    @classmethod
    def from_loss(cls, loss, **hyper) -> "ReferenceFRL":
        """Copy the online and target weights of an ``FRLLoss`` (MLP nets, local critics on)."""
        ref = cls(uav_actor=layers_of(loss.uav_actor_params, input_major=True),
                  bs_actor=layers_of(loss.bs_actor_params, input_major=True),
                  global_critics=layers_of(loss.global_critic_params, input_major=False),
                  uav_local=layers_of(loss.uav_local_critic_params, input_major=True),
                  bs_local=layers_of(loss.bs_local_critic_params, input_major=True),
                  gamma=loss.gamma,
                  policy_noise=loss.policy_noise, noise_clip=loss.noise_clip, **hyper)
        for name, params in (("uav_actor", loss.target_uav_actor_params),
                             ("bs_actor", loss.target_bs_actor_params),
                             ("global", loss.target_global_critic_params),
                             ("uav_local", loss.target_uav_local_critic_params),
                             ("bs_local", loss.target_bs_local_critic_params)):
            pairs = layers_of(params, input_major=name != "global")
            for (wt, bt), (w, b) in zip(ref.targets[name], pairs):
                wt.copy_(w)
                bt.copy_(b)
        return ref

    # ----------------------------------------------------------- batch
    @staticmethod
    def unpack(batch: TensorDictBase) -> dict[str, Tensor]:
        """Agent-leading views of the batch: ``[n_agents, N, ·]`` (state ``[N, S]``)."""
        def agents(key):  # [N, n, d] -> [n, N, d]
            return batch.get(key).transpose(0, 1)

        return {
            "obs_u": agents(("uav", "observation")), "obs_b": agents(("bs", "observation")),
            "act_u": agents(("uav", "action")), "act_b": agents(("bs", "action")),
            "next_obs_u": agents(("next", "uav", "observation")),
            "next_obs_b": agents(("next", "bs", "observation")),
            "r_u": agents(("next", "uav", "reward")), "r_b": agents(("next", "bs", "reward")),
            "live_u": (~agents(("next", "uav", "terminated"))).float(),
            "live_b": (~agents(("next", "bs", "terminated"))).float(),
            "state": batch.get("state"), "next_state": batch.get(("next", "state")),
        }

    @staticmethod
    def joint(uav: Tensor, bs: Tensor) -> Tensor:
        """``[M, N, A_U]``, ``[1, N, A_B]`` -> ``[N, M·A_U + A_B]`` (UAVs in order, then BS)."""
        return torch.cat([uav.transpose(0, 1).flatten(1), bs[0]], dim=-1)

    # ----------------------------------------------------------- losses
    def critic_loss(self, b: dict[str, Tensor]) -> dict[str, Tensor]:
        """``loss_global``, ``loss_local_uav``, ``loss_local_bs`` and their sum ``loss_critic``."""
        t, n = self.targets, self.nets
        with torch.no_grad():
            uav_next = torch.tanh(mlp(t["uav_actor"], b["next_obs_u"]))      # [M, N, A_U]
            bs_next = torch.tanh(mlp(t["bs_actor"], b["next_obs_b"]))        # [1, N, A_B]
            # drawn batch-leading [N, n, A] as the loss draws it, so one seed gives both
            # the same noise
            noise_u = (torch.randn(uav_next.shape[1], uav_next.shape[0], uav_next.shape[2])
                       * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)
            noise_b = (torch.randn(bs_next.shape[1], 1, bs_next.shape[2])
                       * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)
            smooth_u = (uav_next + noise_u.transpose(0, 1)).clamp(-1.0, 1.0)
            smooth_b = (bs_next + noise_b.transpose(0, 1)).clamp(-1.0, 1.0)
            x_next = torch.cat([b["next_state"], self.joint(smooth_u, smooth_b)], -1)
            q_next = mlp(t["global"], x_next.expand(len(t["global"][0][0]), *x_next.shape))
            y_g = b["r_b"][0] + self.gamma * b["live_b"][0] * q_next.min(0).values   # [N, 1]
            y_u = b["r_u"] + self.gamma * b["live_u"] * mlp(
                t["uav_local"], torch.cat([b["next_obs_u"], uav_next], -1))          # [M, N, 1]
            y_b = b["r_b"] + self.gamma * b["live_b"] * mlp(
                t["bs_local"], torch.cat([b["next_obs_b"], bs_next], -1))
        x = torch.cat([b["state"], self.joint(b["act_u"], b["act_b"])], -1)
        q = mlp(n["global"], x.expand(len(n["global"][0][0]), *x.shape))             # [J, N, 1]
        out = {"loss_global": (q - y_g).pow(2).mean((1, 2)).sum(),
               "loss_local_uav": (mlp(n["uav_local"], torch.cat([b["obs_u"], b["act_u"]], -1))
                                  - y_u).pow(2).mean((1, 2)).sum(),
               "loss_local_bs": (mlp(n["bs_local"], torch.cat([b["obs_b"], b["act_b"]], -1))
                                 - y_b).pow(2).mean((1, 2)).sum()}
        out["loss_critic"] = out["loss_global"] + out["loss_local_uav"] + out["loss_local_bs"]
        return out

    def actor_loss(self, b: dict[str, Tensor]) -> dict[str, Tensor]:
        """``−Σ_i mean_N Q^g_1(s, a_{−i}, μ_i) − Σ_i mean_N Q_i(o_i, μ_i)`` (critics detached)."""
        n = self.nets
        uav_pi = torch.tanh(mlp(n["uav_actor"], b["obs_u"]))                  # [M, N, A_U]
        bs_pi = torch.tanh(mlp(n["bs_actor"], b["obs_b"]))                    # [1, N, A_B]
        m, batch = uav_pi.shape[:2]
        rows = torch.arange(m + 1)
        sel_u = (rows[:, None] == torch.arange(m)[None, :])[:, :, None, None]  # [M+1, M, 1, 1]
        uav_rows = torch.where(sel_u, uav_pi.unsqueeze(0), b["act_u"].unsqueeze(0))
        bs_rows = torch.where((rows == m)[:, None, None], bs_pi, b["act_b"])    # [M+1, N, A_B]
        x = torch.cat([b["state"].expand(m + 1, *b["state"].shape),
                       uav_rows.permute(0, 2, 1, 3).flatten(2), bs_rows], -1)   # [M+1, N, in]
        q_g = mlp(_detached(n["global"], 1), x.reshape(1, (m + 1) * batch, -1))
        q_u = mlp(_detached(n["uav_local"]), torch.cat([b["obs_u"], uav_pi], -1))
        q_b = mlp(_detached(n["bs_local"]), torch.cat([b["obs_b"], bs_pi], -1))
        out = {"loss_actor_global": -q_g.reshape(m + 1, batch).mean(1).sum(),
               "loss_actor_local": -(q_u.mean((1, 2)).sum() + q_b.mean((1, 2)).sum())}
        out["loss_actor"] = out["loss_actor_global"] + out["loss_actor_local"]
        return out

    # ----------------------------------------------------------- update
    def update(self, batch: TensorDictBase) -> None:
        """One critic step; every ``policy_delay``: actor step, soft update, federation."""
        b = self.unpack(batch)
        self.critic_optim.zero_grad(set_to_none=True)
        self.critic_loss(b)["loss_critic"].backward()
        self.critic_optim.step()
        self.critic_updates += 1
        if self.critic_updates % self.policy_delay:
            return
        self.actor_optim.zero_grad(set_to_none=True)
        self.actor_loss(b)["loss_actor"].backward()
        self.actor_optim.step()
        self.actor_updates += 1
        with torch.no_grad():
            torch._foreach_lerp_(self._target, self._online, self.tau)
            if self.federation_every and self.actor_updates % self.federation_every == 0:
                for w, bias in self.nets["uav_actor"]:
                    for p in (w, bias):
                        p.copy_(torch.einsum("mj,jk->mk", self.omega, p.reshape(len(p), -1))
                                .reshape(p.shape))
