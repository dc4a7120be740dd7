"""A/B of the CPU kernel against an earlier commit's kernel, or against another lane width.

Builds ``uavmec/env/csrc/slot_cpu.cpp`` as it was at ``--base`` (``git show``, so run it
in a clone), or the current source with ``--base-lanes`` lanes (8 or 16), beside the
current default build, and times ``env.step_tensors`` (the whole env step
without TorchRL plumbing; actions drawn once beforehand, so the timing is the env's own)
with each kernel in turn on the same env, ``--windows`` rounds of alternated windows at
each B. The ratio is taken per pair of windows, so load drifting on a shared machine
cannot fake it (docs/performance.md). One torch thread unless ``--threads``. The base
kernel is called through the current wrapper, so it must take the same parameter lists:
a commit before ec9f61a (10 integer parameters, no observation dtype) fails with the
kernel's "bad parameter count".

Usage: ``python experiments/bench_kernel_ab.py --base ec9f61a | --base-lanes 8
[--batches 1 64 1024 4096] [--windows 9] [--threads 1] [--env '{"num_devices": 9}'] [--lanes 8]
[--seed 0]
[--out results/bench_kernel_ab.json]`` (``--env``: ``make_env`` keywords, JSON)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    base = ap.add_mutually_exclusive_group(required=True)
    base.add_argument("--base", help="commit whose kernel is the baseline")
    base.add_argument("--base-lanes", type=int, choices=(8, 16),
                      help="the current kernel built with this many lanes is the baseline")
    ap.add_argument("--env", type=json.loads, default={}, help="make_env keywords (JSON)")
    ap.add_argument("--seed", type=int, default=0, help="the env's and the actions' seed")
    ap.add_argument("--lanes", type=int, choices=(8, 16), default=None,
                    help="build both kernels with this many lanes (default: the machine's)")
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024, 4096])
    ap.add_argument("--windows", type=int, default=9)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()

    import torch
    from torch.utils import cpp_extension

    from uavmec import make_env
    from uavmec.env import cpu_kernel

    torch.set_num_threads(args.threads)
    if args.base_lanes is not None:
        base_kernel = cpu_kernel.load_kernel(lanes=args.base_lanes)
    else:
        tmpdir, sources = Path(tempfile.mkdtemp()), []
        for name in ("slot_cpu.cpp", "uniform_cpu.cpp"):  # the sampler's file since 2026-12-21
            res = subprocess.run(["git", "show", f"{args.base}:uavmec/env/csrc/{name}"],
                                 cwd=ROOT, capture_output=True, text=True)
            if res.returncode != 0 and name == "slot_cpu.cpp":
                raise SystemExit(f"no slot_cpu.cpp at {args.base}: {res.stderr.strip()}")
            if res.returncode == 0:
                (tmpdir / name).write_text(res.stdout)
                sources.append(str(tmpdir / name))
        width = [] if args.lanes is None else [f"-DUAVMEC_LANES={args.lanes}"]
        base_kernel = cpp_extension.load(name=f"uavmec_slot_cpu_base{args.lanes or ''}",
                                         sources=sources,
                                         extra_cflags=[*cpu_kernel.CFLAGS, *width],
                                         extra_ldflags=["-fopenmp"])
    kernels = {"base": base_kernel, "head": cpu_kernel.load_kernel(lanes=args.lanes)}
    rows = []
    for batch in args.batches:
        env = make_env(batch_size=(batch,), seed=args.seed, compile_slot=True, **args.env)
        cfg, gen = env.cfg, torch.Generator().manual_seed(args.seed)
        env.reset()
        uav_a = torch.rand(batch, cfg.num_uavs, cfg.uav_action_dim, generator=gen) * 2 - 1
        bs_a = torch.rand(batch, 1, cfg.bs_action_dim, generator=gen) * 2 - 1
        for _ in range(40):
            env.step_tensors(uav_a, bs_a)
        steps = max(20, min(2000, 200_000 // batch))
        times: dict[str, list[float]] = {name: [] for name in kernels}
        for _ in range(args.windows):
            for name, mod in kernels.items():
                env._transition_fn._slot = mod.slot
                env.step_tensors(uav_a, bs_a)
                t0 = time.perf_counter()
                for _ in range(steps):
                    env.step_tensors(uav_a, bs_a)
                times[name].append((time.perf_counter() - t0) / steps)
        ratios = [b / h for b, h in zip(times["base"], times["head"])]
        row = {"batch": batch, "steps_per_window": steps,
               **{f"{name}_ms_per_step": 1e3 * statistics.median(t) for name, t in times.items()},
               **{f"{name}_env_steps_per_s": batch / statistics.median(t)
                  for name, t in times.items()},
               "head_over_base": statistics.median(ratios), "head_over_base_per_window": ratios,
               "loadavg": os.getloadavg()}
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "head_over_base_per_window"}),
              flush=True)
    record = {"command": "python " + shlex.join(["experiments/bench_kernel_ab.py", *sys.argv[1:]]),
              "base": args.base or f"HEAD with {args.base_lanes} lanes",
              "head_lanes": getattr(kernels["head"], "lanes", None), "env": args.env,
              "seed": args.seed,
              "head": subprocess.run(
                  ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                  text=True).stdout.strip(),
              "threads": args.threads, "machine": platform.platform(),
              "cpu": _cpu_model(), "torch": torch.__version__,
              "cpu_capability": torch.backends.cpu.get_cpu_capability(), "rows": rows}
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        part = args.out.with_suffix(".part")
        part.write_text(json.dumps(record, indent=1) + "\n")
        os.replace(part, args.out)  # atomic: a killed run leaves the old record


def _cpu_model() -> str:
    """``model name`` and family/model numbers from /proc/cpuinfo (the VM's CPU varies)."""
    try:
        info = dict(line.split(":", 1) for line in Path("/proc/cpuinfo").read_text().splitlines()
                    if ":" in line)
    except OSError:
        return platform.processor()
    info = {k.strip(): v.strip() for k, v in info.items()}
    avx512 = "avx512f" in info.get("flags", "").split()
    return (f"{info.get('model name', '?')} family {info.get('cpu family', '?')} model "
            f"{info.get('model', '?')}{' avx512f' if avx512 else ''}")


if __name__ == "__main__":
    main()
