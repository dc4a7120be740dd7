"""How much of greedy's advantage is the trajectory, how much the rest?

``python experiments/heuristic_decomposition.py [--seed S] [--episodes E] [env.key=value ...]``

Plays policies that mix one heuristic's moves with another's (or a fixed rule's)
scheduling/power/CPU on the same episodes (eval seed ``S + 1000003``, as a
training run of seed S) and prints BS/UAV AoI per mix as JSON lines. Moves:
greedy, static (k-means hover), hover (zero move), random (uniform); the rest:
greedy's or random's.
"""
from __future__ import annotations

import argparse
import json
import sys

import torch
from tensordict.nn import TensorDictModuleBase

from uavmec.env.config import EnvConfig
from uavmec.evaluation import evaluate_policy
from uavmec.policies import make_heuristic

sys.path.insert(0, "experiments")
from policy_decomposition import Swap  # noqa: E402


class Hover(TensorDictModuleBase):
    """Zero UAV actions (only its moves are used: hover where the UAV is)."""

    in_keys = [("info", "uav_pos")]
    out_keys = [("uav", "action")]

    def __init__(self, cfg: EnvConfig) -> None:
        super().__init__()
        self.dim = cfg.uav_action_dim

    def forward(self, td):
        pos = td.get(("info", "uav_pos"))
        td.set(("uav", "action"), pos.new_zeros(*pos.shape[:-1], self.dim))
        return td


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("overrides", nargs="*")
    a = ap.parse_args()
    torch.set_num_threads(1)
    env = {k.removeprefix("env."): v for k, v in (o.split("=", 1) for o in a.overrides)}
    cfg = EnvConfig.from_dict({k: json.loads(v) if v[:1].isdigit() or v in ("true", "false")
                               else v for k, v in env.items()})
    h = {n: make_heuristic(n, cfg, seed=a.seed) for n in ("greedy", "static", "random")}
    h["hover"] = Hover(cfg)
    mixes = {f"{m}+{r}": Swap(h[r], h[m], "move", cfg)
             for m in ("greedy", "static", "hover", "random") for r in ("greedy", "random")}
    for name, pol in mixes.items():
        h["random"]._gen = None
        res = evaluate_policy(pol, cfg, episodes=a.episodes, seed=a.seed + 1000003)
        print(json.dumps({"moves+rest": name, "seed": a.seed, "aoi_bs": round(res["aoi_bs"], 3),
                          "aoi_uav": round(res["aoi_uav"], 3)}))


if __name__ == "__main__":
    main()
