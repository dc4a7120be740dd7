"""Which part of a trained policy is weak?  ``python experiments/policy_decomposition.py RUN [RUN ...]``

Loads ``outputs/learning/RUN`` (metrics.json + checkpoints/last.pt) and evaluates, on the
run's own evaluation episodes, the learned policy with one action part at a time replaced
by greedy's: moves, hop-1 scores, power/weights/CPU of the UAVs, the BS action; and
greedy with only that part taken from the learned policy. Prints one JSON line per run.
"""
from __future__ import annotations

import json
import sys

import torch
from tensordict.nn import TensorDictModuleBase

from uavmec.env.config import EnvConfig
from uavmec.checkpoints import load_checkpoint, restore_learner
from uavmec.evaluation import evaluate_policy
from uavmec.policies import make_heuristic


def load(run: str):
    """(metrics.json, training env config, trained learner, run config) of ``outputs/learning/RUN``."""
    ckpt, cfg, _ = load_checkpoint(f"outputs/learning/{run}")
    learner, env_cfg = restore_learner(cfg, ckpt["learner"])
    m = json.load(open(f"outputs/learning/{run}/metrics.json"))
    return m, env_cfg, learner, cfg


def parts(cfg: EnvConfig) -> dict[str, slice]:
    k, l_ = cfg.num_devices, cfg.hop2_subcarriers
    return {"move": slice(0, 2), "score": slice(2, 2 + k), "power_weight_cpu": slice(2 + k, None)}


class Swap(TensorDictModuleBase):
    """UAV action part ``part`` (or the whole BS action for ``"bs"``) from ``donor``, rest from ``base``."""

    in_keys = make_heuristic("greedy", EnvConfig()).in_keys + [("uav", "observation"),
                                                             ("bs", "observation")]
    out_keys = [("uav", "action"), ("bs", "action")]

    def __init__(self, base, donor, part: str, cfg: EnvConfig) -> None:
        super().__init__()
        self.base, self.donor, self.part, self.sl = base, donor, part, parts(cfg)

    def forward(self, td):
        b = self.donor(td.clone())   # donor first: a random donor draws before a random base
        a = self.base(td.clone())
        ua, ba = a["uav", "action"].clone(), a["bs", "action"].clone()
        if self.part == "bs":
            ba = b["bs", "action"]
        else:
            s = self.sl[self.part]
            ua[..., s] = b["uav", "action"][..., s]
        td["uav", "action"], td["bs", "action"] = ua, ba
        return td


def main() -> None:
    torch.set_num_threads(1)
    for run in sys.argv[1:]:
        m, cfg, learner, _ = load(run)
        prior = learner.prior
        greedy, pol = make_heuristic("greedy", cfg), learner.policy
        kw = {"episodes": m["eval_episodes"], "seed": m["eval_seed"], "prior": prior}
        out = {"run": run, "learned": evaluate_policy(pol, cfg, **kw)["aoi_bs"],
               "greedy": evaluate_policy(greedy, cfg, **kw)["aoi_bs"]}
        for part in ("move", "score", "power_weight_cpu", "bs"):
            out[f"learned_but_greedy_{part}"] = evaluate_policy(Swap(pol, greedy, part, cfg), cfg,
                                                                **kw)["aoi_bs"]
            out[f"greedy_but_learned_{part}"] = evaluate_policy(Swap(greedy, pol, part, cfg), cfg,
                                                                **kw)["aoi_bs"]
        print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in out.items()}))


if __name__ == "__main__":
    main()
