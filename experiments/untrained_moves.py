"""How good are the *untrained* cell head's moves?  ``python experiments/untrained_moves.py RUN ...``

For each run, builds the same learner without loading the checkpoint (the untrained
policy of that seed) and evaluates greedy with the untrained moves, on the run's
episodes, next to greedy with the trained moves (experiments/policy_decomposition.py).
Separates what the move head's architecture gives from what training adds.
"""
from __future__ import annotations

import json
import sys

import torch

sys.path.insert(0, "experiments")
from policy_decomposition import Swap, load  # noqa: E402

from uavmec.checkpoints import restore_learner  # noqa: E402
from uavmec.evaluation import evaluate_policy  # noqa: E402
from uavmec.policies import make_heuristic  # noqa: E402


def main() -> None:
    torch.set_num_threads(1)
    for run in sys.argv[1:]:
        m, cfg, trained, run_cfg = load(run)
        prior = trained.prior
        fresh, _ = restore_learner(run_cfg, None)   # the run's untrained learner
        greedy = make_heuristic("greedy", cfg)
        kw = {"episodes": m["eval_episodes"], "seed": m["eval_seed"], "prior": prior}
        out = {"run": run, "greedy": m["greedy_aoi_bs"], "learned": m["aoi_bs"],
               "untrained": evaluate_policy(fresh.policy, cfg, **kw)["aoi_bs"],
               "greedy_with_untrained_moves": evaluate_policy(Swap(greedy, fresh.policy, "move", cfg),
                                                              cfg, **kw)["aoi_bs"],
               "greedy_with_trained_moves": evaluate_policy(Swap(greedy, trained.policy, "move", cfg),
                                                            cfg, **kw)["aoi_bs"]}
        print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in out.items()}))


if __name__ == "__main__":
    main()
