"""Environment throughput benchmark (``make bench``): env-steps/s and peak memory.

For each batch size B ∈ {1, 64, 1024, 4096} a fresh subprocess builds the
default scenario, steps it with uniform random actions (drawn inside the timed
loop) through ``env.step`` + ``step_mdp`` (auto-reset included), and reports
env-steps per second (B × steps / wall time) and the process's peak resident
memory (or CUDA peak allocation). The ratio B=4096 / B=1 comes from the same run.

Usage: ``python experiments/bench_env.py [--device cpu] [--compile] [--seconds 5]``
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

BATCHES = (1, 64, 1024, 4096)


def measure(batch: int, *, device: str, compile: bool, seconds: float, threads: int) -> dict:
    import torch

    from uavmec.env.config import EnvConfig
    from uavmec.env.two_hop import TwoHopAoIEnv

    torch.set_num_threads(threads)
    env = TwoHopAoIEnv(EnvConfig(), batch_size=(batch,), seed=0, device=device,
                       compile_slot=compile)
    td = env.reset()
    cfg = env.cfg
    gen = torch.Generator(device=device).manual_seed(0)

    def act(td):
        td.set(("uav", "action"), torch.rand(batch, cfg.num_uavs, cfg.uav_action_dim,
                                             generator=gen, device=device) * 2 - 1)
        td.set(("bs", "action"), torch.rand(batch, 1, cfg.bs_action_dim, generator=gen,
                                            device=device) * 2 - 1)
        return td

    for _ in range(5):  # warm-up (and compilation)
        _, td = env.step_and_maybe_reset(act(td))
    if device.startswith("cuda"):
        torch.cuda.synchronize()
        torch.cuda.reset_peak_memory_stats()
    steps, t0 = 0, time.perf_counter()
    while True:
        _, td = env.step_and_maybe_reset(act(td))
        steps += 1
        if steps % 10 == 0 or batch >= 1024:
            if device.startswith("cuda"):
                torch.cuda.synchronize()
            if time.perf_counter() - t0 >= seconds:
                break
    wall = time.perf_counter() - t0
    out = {"batch": batch, "steps": steps, "wall_s": wall,
           "env_steps_per_s": batch * steps / wall, "ms_per_step": 1e3 * wall / steps,
           "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    if device.startswith("cuda"):
        out["cuda_peak_mb"] = torch.cuda.max_memory_allocated() / 2**20
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--compile", action="store_true", help="torch.compile the slot simulation")
    p.add_argument("--seconds", type=float, default=5.0, help="timed seconds per batch size")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--batches", type=int, nargs="*", default=list(BATCHES))
    p.add_argument("--single", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--out", default="results/bench_env.json")
    a = p.parse_args()
    if a.single is not None:
        print(json.dumps(measure(a.single, device=a.device, compile=a.compile,
                                 seconds=a.seconds, threads=a.threads)))
        return
    rows = []
    for b in a.batches:
        cmd = [sys.executable, __file__, "--single", str(b), "--device", a.device,
               "--seconds", str(a.seconds), "--threads", str(a.threads)]
        if a.compile:
            cmd.append("--compile")
        res = subprocess.run(cmd, capture_output=True, text=True, check=True)
        rows.append(json.loads(res.stdout.strip().splitlines()[-1]))
        r = rows[-1]
        print(f"B={b:5d}  {r['env_steps_per_s']:12,.0f} env-steps/s  {r['ms_per_step']:8.2f} ms/step"
              f"  peak RSS {r['peak_rss_mb']:8.1f} MB", flush=True)
    rate = {r["batch"]: r["env_steps_per_s"] for r in rows}
    summary = {"device": a.device, "compile": a.compile, "threads": a.threads,
               "machine": platform.platform(), "processor": platform.processor(),
               "rows": rows}
    if 1 in rate and 4096 in rate:
        summary["ratio_4096_over_1"] = rate[4096] / rate[1]
        print(f"ratio B=4096 / B=1: {summary['ratio_4096_over_1']:.0f}x  "
              f"(target ≥ 300x and ≥ 500,000 env-steps/s at B=4096)")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summary, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
