"""How fast could an exact float32 FRL update be on this core? The products alone, timed.

Records every matrix product of the project's FRL update (``bench_learner.py``'s
``--algo frl --net quick|paper --learning default``: forward, backward, both steps) with
``torch.profiler`` (shapes and counts over ``--updates`` updates), then replays exactly
those products on fresh tensors, alone, in a loop: no autograd, no elementwise ops, no
Python around them. That replay is a floor for any float32 implementation that does
these products with this machine's BLAS. It is timed alternated with the plain-PyTorch
reference update (``experiments/reference_learner.py``) and the learner's update, in one
process, and the row says what the issue's target (≥ 1.5× the reference) would need:
``target_ms = reference_ms / 1.5`` against ``products_ms``.

Usage: ``python experiments/learner_product_floor.py [--net quick|paper] [--rounds 9]
[--threads 1] [--out results/learner_product_floor.json]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

PRODUCTS = {"aten::mm": torch.mm, "aten::addmm": torch.addmm, "aten::bmm": torch.bmm,
            "aten::baddbmm": torch.baddbmm}
"""The products recorded and replayed, by profiler name."""
BIASED = ("aten::addmm", "aten::baddbmm")
"""Those with a bias operand first (then the two factors, then the scalars beta, alpha)."""


def recorded_products(learner, batch, updates: int) -> list[tuple[str, list, int]]:
    """``(op, input shapes, calls per update)`` of every product in ``updates`` updates."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        for _ in range(updates):
            learner.update(batch)
    rows = []
    for e in prof.key_averages(group_by_input_shape=True):
        if e.key in PRODUCTS:
            rows.append((e.key, [list(s) for s in e.input_shapes], e.count))
    return rows


def replayer(rows: list[tuple[str, list, int]], updates: int):
    """A function that runs the recorded products of ``updates`` updates once."""
    calls, flops = [], 0
    for op, shapes, count in rows:
        tensors = shapes[:3] if op in BIASED else shapes[:2]
        calls.append((PRODUCTS[op], tuple(torch.randn(s) for s in tensors), count))
        x, w = tensors[-2:]  # 2·(batch)·n·k·m per product
        flops += 2 * count * (x[0] if len(x) == 3 else 1) * x[-2] * x[-1] * w[-1]

    def run():
        for fn, args, count in calls:
            for _ in range(count):
                fn(*args)

    return run, flops / updates


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--net", choices=("quick", "paper"), default="quick")
    ap.add_argument("--updates", type=int, default=10, help="updates profiled (a multiple of "
                    "the policy delay and of the federation period keeps the mix exact)")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="results/learner_product_floor.json")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.set_flush_denormal(True)
    import bench_learner as bl

    batch_size = 128 if a.net == "quick" else 64
    learner, batch = bl.make("frl", a.net, "default", batch_size)
    ref = bl.reference_for(learner)
    for _ in range(4):
        learner.update(batch)
        ref.update(batch)
    rows = recorded_products(learner, batch, a.updates)
    ref_rows = recorded_products(ref, batch, a.updates)
    floor, flops = replayer(rows, a.updates)
    ref_floor, ref_flops = replayer(ref_rows, a.updates)
    floor()
    ref_floor()

    def per_update(fn, n):  # ms per update
        t0 = time.perf_counter()
        fn(n)
        return (time.perf_counter() - t0) / n * 1e3

    def updates_of(obj):
        def go(n):
            for _ in range(n):
                obj.update(batch)
        return go

    def replays_of(fn):
        def go(n):
            for _ in range(max(1, n // a.updates)):
                fn()
        return go

    runs = {"learner": updates_of(learner), "reference": updates_of(ref),
            "learner_products": replays_of(floor), "reference_products": replays_of(ref_floor)}
    n = 20
    times = {k: [] for k in runs}
    for _ in range(a.rounds):
        for k, fn in runs.items():
            times[k].append(per_update(fn, n))
    med = {k: statistics.median(v) for k, v in times.items()}
    out = {
        "command": " ".join(["python", *sys.argv]), "net": a.net, "batch": batch_size,
        "threads": a.threads, "machine": platform.platform(), "cpu_count": os.cpu_count(),
        "torch": torch.__version__, "rounds": a.rounds, "updates_per_window": n,
        "ms_per_update": med, "ms_per_update_windows": times,
        "gflop_per_update": {"learner": flops / 1e9, "reference": ref_flops / 1e9},
        "gflop_per_s_in_products": {"learner": flops / med["learner_products"] / 1e6,
                                    "reference": ref_flops / med["reference_products"] / 1e6},
        "target_ms": med["reference"] / 1.5,
        "learner_over_reference": med["reference"] / med["learner"],
        "products_over_target": med["learner_products"] / (med["reference"] / 1.5),
        "product_shapes": rows,
    }
    print(f"ms per update (median of {a.rounds} alternated windows of {n}): learner "
          f"{med['learner']:.2f}, reference {med['reference']:.2f} "
          f"({out['learner_over_reference']:.2f}x); the learner's products alone "
          f"{med['learner_products']:.2f} ({flops / 1e9:.3f} GFLOP, "
          f"{out['gflop_per_s_in_products']['learner']:.0f} GFLOP/s), the reference's "
          f"{med['reference_products']:.2f} ({ref_flops / 1e9:.3f} GFLOP)")
    print(f"1.5x the reference needs {out['target_ms']:.2f} ms per update: the products alone "
          f"are {out['products_over_target']:.2f}x that")
    from uavmec.io import atomic_write_json

    print(f"wrote {atomic_write_json(a.out, out)}")


if __name__ == "__main__":
    main()
