"""Where does greedy leave room outside the trajectory? Greedy with one rule changed.

``python experiments/greedy_variants.py [--seeds 0 1 2] [--episodes 16] [env.key=value ...]``

Greedy's hop-1 scores are A^B for every UAV, so when a device is in range of
several UAVs the matching's tie rule (SPEC §4: lower UAV index) picks the UAV,
not its distance or its CPU queue. Each variant keeps greedy's moves, power, CPU
and BS action and changes only the hop-1 scores by a tie-break far smaller than
one slot of age (so the order between devices of different age is greedy's):

* ``nearest``: prefer the nearer UAV (higher rate, shorter upload);
* ``least_loaded``: prefer the UAV with the fewer stage-1 cycles queued;
* ``own_cell``: a UAV scores only devices of its own Voronoi cell (others −1);
* ``cell_bonus_C``: own-cell scores +C/2, others −C/2, clipped to [−1, 1] — what a
  residual ``β·tanh(·)`` on greedy's scores with β = C/2 can express at most.

Prints one JSON line per (variant, seed) on the evaluation episodes of a
training run of that seed (eval seed S + 1000003), plus the mean over seeds.
"""
from __future__ import annotations

import argparse
import json
import sys

import torch
from tensordict import TensorDictBase

from uavmec.env.config import EnvConfig
from uavmec.evaluation import evaluate_policy
from uavmec.physics import horizontal_distance, nearest_uav
from uavmec.policies.heuristics import GreedyPolicy

TIE = 1e-4
"""Size of a tie-break in action units; an age step is ≥ 2/max(A^B) ≈ 0.02."""


class GreedyVariant(GreedyPolicy):
    """Greedy with its hop-1 scores changed by ``rule`` (see the module docstring)."""

    in_keys = GreedyPolicy.in_keys + [("info", "uav_backlog_cycles")]

    def __init__(self, cfg: EnvConfig, rule: str) -> None:
        super().__init__(cfg)
        self.rule = rule

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        super().forward(td)
        if self.rule == "greedy":
            return td
        c = self.cfg
        act = td.get(("uav", "action")).clone()
        scores = act[..., 2:2 + c.num_devices]  # [*B, M, K]
        uav_xy, dev_xy = td.get(("info", "uav_pos")), td.get(("info", "dev_pos"))
        if self.rule == "nearest":
            dist = horizontal_distance(uav_xy, dev_xy)  # [*B, M, K]
            scores = scores - TIE * dist / c.coverage_radius_m
        elif self.rule == "least_loaded":
            load = td.get(("info", "uav_backlog_cycles"))  # [*B, M]
            load = load / load.amax(-1, keepdim=True).clamp_min(1.0)
            scores = scores - TIE * load.unsqueeze(-1)
        elif self.rule == "own_cell":
            near = nearest_uav(uav_xy, dev_xy)
            mine = near.unsqueeze(-2) == torch.arange(c.num_uavs).unsqueeze(-1)
            scores = torch.where(mine, scores, torch.full_like(scores, -1.0))
        elif self.rule.startswith("cell_bonus_"):
            bonus = float(self.rule.removeprefix("cell_bonus_")) / 2
            near = nearest_uav(uav_xy, dev_xy)
            mine = near.unsqueeze(-2) == torch.arange(c.num_uavs).unsqueeze(-1)
            scores = (scores + torch.where(mine, bonus, -bonus)).clamp(-1.0, 1.0)
        else:
            raise ValueError(self.rule)
        act[..., 2:2 + c.num_devices] = scores
        td.set(("uav", "action"), act)
        return td


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--rules", nargs="+", default=["greedy", "nearest", "least_loaded", "own_cell"])
    argv = sys.argv[1:]
    overrides = [x for x in argv if x.startswith("env.") and "=" in x]
    a = ap.parse_args([x for x in argv if x not in overrides])
    a.overrides = overrides
    torch.set_num_threads(1)
    env = {k.removeprefix("env."): v for k, v in (o.split("=", 1) for o in a.overrides)}
    cfg = EnvConfig.from_dict({k: json.loads(v) if v[:1].isdigit() or v in ("true", "false")
                               else v for k, v in env.items()})
    for rule in a.rules:
        vals = []
        for s in a.seeds:
            res = evaluate_policy(GreedyVariant(cfg, rule), cfg, episodes=a.episodes,
                                  seed=s + 1000003)
            vals.append(res["aoi_bs"])
            print(json.dumps({"rule": rule, "seed": s, "aoi_bs": round(res["aoi_bs"], 3),
                              "aoi_uav": round(res["aoi_uav"], 3)}), flush=True)
        print(json.dumps({"rule": rule, "mean_aoi_bs": round(sum(vals) / len(vals), 3)}), flush=True)


if __name__ == "__main__":
    main()
