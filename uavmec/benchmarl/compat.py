"""The one compatibility layer between BenchMARL 1.5.1 and the torchrl this project runs on.

BenchMARL's releases lag torchrl: 1.5.2 (the latest) requires ``torchrl<0.12`` (pip would
downgrade torchrl to 0.11 and pull a CUDA torch through torchvision), and 1.5.1
(``torchrl~=0.10``) installs beside torch 2.13.0 / torchrl 0.15 but was written against
torchrl 0.10, which had two names that torchrl 0.11 removed. :func:`install` puts them
back, each only where the installed torchrl lacks it:

1. ``torchrl.collectors.SyncDataCollector``: BenchMARL's experiment imports it at import
   time; torchrl ≥ 0.11 calls the same single-process collector ``Collector`` (the same
   keywords: ``frames_per_batch``, ``total_frames``, ``device``, ``storing_device``,
   ``init_random_frames``), so the old name is bound to it.
2. ``ClipPPOLoss(critic_coef=…, entropy_coef=…)``: BenchMARL's MAPPO and IPPO pass these;
   torchrl ≥ 0.11 names them ``critic_coeff``/``entropy_coeff`` and refuses the old ones.
   The ``ClipPPOLoss`` those two modules see becomes a subclass that renames the two
   keywords (same values, same loss).

Nothing else is changed; every other BenchMARL algorithm runs as released.
``tests/test_benchmarl.py`` checks each patch is needed and in place, and runs an
on-policy (MAPPO) and an off-policy (MADDPG) iteration through it. :func:`install` is
idempotent and called by :mod:`uavmec.benchmarl` before BenchMARL is imported.
"""

from __future__ import annotations

import inspect
from typing import Any

PATCHES: list[str] = []
"""What :func:`install` patched in this process (empty until it ran, or if nothing was needed)."""

_RENAMED_PPO_KEYWORDS = {"critic_coef": "critic_coeff", "entropy_coef": "entropy_coeff"}


def _ppo_loss_takes_old_keywords(loss_cls: type) -> bool:
    params = inspect.signature(loss_cls.__init__).parameters
    return "critic_coef" in params


def _renaming_ppo_loss(loss_cls: type) -> type:
    """A subclass of ``loss_cls`` that accepts BenchMARL's ``critic_coef``/``entropy_coef``."""

    class ClipPPOLoss(loss_cls):  # type: ignore[misc, valid-type]
        __doc__ = (f"torchrl's ``{loss_cls.__name__}``, also accepting BenchMARL 1.5.1's "
                   "``critic_coef``/``entropy_coef`` (renamed ``critic_coeff``/"
                   "``entropy_coeff`` in torchrl 0.11): :mod:`uavmec.benchmarl.compat`.")
        _uavmec_compat = True

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            for old, new in _RENAMED_PPO_KEYWORDS.items():
                if old in kwargs:
                    kwargs.setdefault(new, kwargs.pop(old))
            super().__init__(*args, **kwargs)

    ClipPPOLoss.__qualname__ = ClipPPOLoss.__name__ = loss_cls.__name__
    return ClipPPOLoss


def install() -> list[str]:
    """Patch what BenchMARL 1.5.1 needs from the installed torchrl; returns :data:`PATCHES`.

    Call before ``import benchmarl`` (its experiment module imports ``SyncDataCollector``
    at import time). Safe to call again.
    """
    import torchrl.collectors as collectors

    if not hasattr(collectors, "SyncDataCollector"):
        collectors.SyncDataCollector = collectors.Collector
        PATCHES.append("torchrl.collectors.SyncDataCollector = torchrl.collectors.Collector")

    from torchrl.objectives import ClipPPOLoss

    if not _ppo_loss_takes_old_keywords(ClipPPOLoss):
        import benchmarl.algorithms.ippo as ippo
        import benchmarl.algorithms.mappo as mappo

        for module in (mappo, ippo):
            if not getattr(module.ClipPPOLoss, "_uavmec_compat", False):
                module.ClipPPOLoss = _renaming_ppo_loss(module.ClipPPOLoss)
                PATCHES.append(f"{module.__name__}.ClipPPOLoss accepts critic_coef/entropy_coef")
    return PATCHES
