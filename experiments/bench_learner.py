"""Gradient-update throughput of the learners (a benchmark, not a test).

Times ``Learner.update`` on replay-shaped synthetic batches for FRL and MADDPG
at the ``quick`` and ``paper`` network sizes on the default scenario, and
prints updates per second (one critic step each; actor steps as scheduled).

Usage: ``python experiments/bench_learner.py [--threads 1] [--seconds 10]``
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from uavmec.env.config import EnvConfig
from uavmec.objectives.common import fake_batch
from uavmec.training.learner import make_learner

NETS = {
    "quick": {"actor_hidden": [128, 128], "local_critic_hidden": [128, 128],
              "global_critic_hidden": [128, 128]},
    "paper": {"actor_hidden": [2048, 1024, 512], "local_critic_hidden": [1024, 512],
              "global_critic_hidden": [2048, 1024]},
}
BATCH = {"quick": 128, "paper": 64}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--out", default="results/bench_learner.json")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    cfg = EnvConfig()
    rows = []
    for size, net in NETS.items():
        batch = fake_batch(cfg, BATCH[size], generator=torch.Generator().manual_seed(0))
        for algo in ("frl", "maddpg"):
            learner = make_learner(algo, cfg, net=net, seed=0)
            for _ in range(2):
                learner.update(batch)
            n, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < a.seconds or n < 3:
                learner.update(batch)
                n += 1
            rate = n / (time.perf_counter() - t0)
            rows.append({"net": size, "algo": algo, "batch": BATCH[size], "updates_per_s": rate})
            print(f"{size:6s} {algo:7s} batch {BATCH[size]:4d}: {rate:8.2f} updates/s", flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"threads": a.threads, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
