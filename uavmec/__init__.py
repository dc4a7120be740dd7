"""uavmec: two-hop age-of-information scheduling for multi-UAV mobile edge computing.

Importing the package has no side effects; :func:`make_env` builds the batched
TorchRL environment of SPEC §9.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"
__all__ = ["make_env", "EnvConfig", "__version__"]

from uavmec.env.config import EnvConfig


def make_env(*, batch_size: tuple[int, ...] | int = (), seed: int | None = None,
             device: str = "cpu", compile_slot: bool = False,
             obs_dtype: Any = "float32", rng: str = "torch", **env_overrides: Any):
    """Build a :class:`~uavmec.env.two_hop.TwoHopAoIEnv` (SPEC §14).

    Args:
        batch_size: env batch shape, ``()`` or ``(B,)``.
        seed: seed of the environment's RNG (positions, tasks, fading).
        device: torch device of every tensor.
        compile_slot: the fast mode: ``True`` runs the whole step by the C++ loop over
            environments (:mod:`uavmec.env.cpu_kernel`; same values as eager; the first
            step builds it, which needs a C++ compiler). CPU only, on the torch the
            kernel is verified on; elsewhere, or for anything but ``True``/``False``,
            :class:`~uavmec.env.ConfigError` naming ``compile_slot``.
        obs_dtype: dtype of the observations and the state: ``"float32"`` (default),
            ``"float16"`` or ``"bfloat16"`` (or the ``torch.dtype``); the dynamics stay
            float32 (:class:`~uavmec.env.two_hop.TwoHopAoIEnv`). Anything else raises
            :class:`~uavmec.env.ConfigError` naming ``obs_dtype``.
        rng: the env's generator, ``"torch"`` (default) or ``"splitmix64"`` (a counter-based
            stream: same distributions, cheaper and parallel on the CPU, the same random
            numbers on every device; :class:`~uavmec.env.two_hop.TwoHopAoIEnv`).
        **env_overrides: keys of :class:`EnvConfig` (SPEC §14 names).

    Examples:
        >>> env = make_env(batch_size=(4,), seed=0, num_devices=9)
        >>> env.rollout(3).batch_size
        torch.Size([4, 3])
    """
    from uavmec.env.two_hop import TwoHopAoIEnv

    cfg = EnvConfig.from_dict(env_overrides)
    return TwoHopAoIEnv(cfg, batch_size=batch_size, seed=seed, device=device,
                        compile_slot=compile_slot, obs_dtype=obs_dtype, rng=rng)
