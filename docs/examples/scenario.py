"""Compose the example scenario ``env=dense_ofdma`` and evaluate ``greedy`` on it.

The scenario lives outside the framework, in ``docs/examples/conf/env/dense_ofdma.yaml``;
Hydra finds it through ``hydra.searchpath``, the framework's ``conf/`` stays as it is.
Run from the repository root::

    python docs/examples/scenario.py            # a few episodes, prints one JSON line

See docs/guides/add-a-scenario.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hydra import compose, initialize_config_dir

from uavmec.analysis.lower_bound import lower_bound_bs_aoi
from uavmec.cli import CONF_DIR, env_config_from
from uavmec.env.config import EnvConfig
from uavmec.training.evaluation import evaluate_policy
from uavmec.policies import make_heuristic

EXAMPLE_CONF = Path(__file__).resolve().parent / "conf"
"""The user's config folder: ``env/dense_ofdma.yaml`` (and ``experiment/speed_vs_aoi.yaml``)."""
SEARCHPATH = f"hydra.searchpath=[file://{EXAMPLE_CONF}]"
"""The override that adds it to Hydra's search path (the same on every command line)."""


def scenario(name: str = "dense_ofdma", overrides: tuple[str, ...] = ()) -> EnvConfig:
    """The validated ``EnvConfig`` of ``env=<name>`` composed as ``uavmec.evaluate`` does."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("evaluate", overrides=[SEARCHPATH, f"env={name}", *overrides])
    return env_config_from(cfg)


def evaluate_greedy(cfg: EnvConfig, *, episodes: int = 2, seed: int = 0) -> dict[str, float]:
    """Mean AoI of ``greedy`` on ``episodes`` episodes of ``cfg``, next to the lower bound."""
    out = evaluate_policy(make_heuristic("greedy", cfg), cfg, episodes=episodes, seed=seed)
    return {"aoi_uav": out["aoi_uav"], "aoi_bs": out["aoi_bs"],
            "lower_bound_bs": lower_bound_bs_aoi(cfg)}


if __name__ == "__main__":
    episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    cfg = scenario()
    print(json.dumps({"num_devices": cfg.num_devices, "noma_users": cfg.noma_users,
                      **evaluate_greedy(cfg, episodes=episodes)}))
