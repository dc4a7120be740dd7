"""An experiment for issue 8's item 1: how fast is FRL's critic step without Python and autograd?

``experiments/csrc/frl_critic_step.cpp`` is the critic step of the plain-PyTorch reference
(``experiments/reference_learner.py``: targets with smoothing, twin global and local
critics, TD(0) losses) as one C++ call with the backward written out. This script
1. checks it against the reference's autograd on one batch: the same losses and
   gradients (to 1e-5), with the same smoothing noise;
2. times the two critic steps (loss, backward, the same fused Adam step) alternated in
   one process, ``--rounds`` windows of ``--steps`` steps each, median per-pair ratio.
The package does not use it. It measures how much of the update is Python and autograd
(docs/performance.md, "The products' floor").

Usage: ``python experiments/bench_critic_step_cpp.py [--net quick|paper] [--rounds 11]
[--steps 20] [--out results/bench_critic_step_cpp.json]``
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


def load():
    from torch.utils import cpp_extension

    return cpp_extension.load(name="uavmec_frl_critic_step",
                              sources=[str(ROOT / "experiments" / "csrc" / "frl_critic_step.cpp")],
                              extra_cflags=["-O3", "-march=native"])


def split(layers):
    return [w for w, _ in layers], [b for _, b in layers]


def cpp_step(mod, ref, b: dict):
    """The C++ critic step's losses and gradients, noise drawn as the reference draws it."""
    n, t = ref.nets, ref.targets
    m, batch, a_u = b["act_u"].shape
    noise_u = torch.randn(batch, m, a_u)
    noise_b = torch.randn(batch, 1, b["act_b"].shape[2])
    args = []
    for layers in (t["uav_actor"], t["bs_actor"], n["global"], t["global"], n["uav_local"],
                   t["uav_local"], n["bs_local"], t["bs_local"]):
        args += split(layers)
    keys = ("obs_u", "obs_b", "act_u", "act_b", "next_obs_u", "next_obs_b", "r_u", "r_b",
            "live_u", "live_b", "state", "next_state")
    out = mod.critic_step(*args, [b[k] for k in keys], noise_u, noise_b, ref.gamma,
                          ref.policy_noise, ref.noise_clip)
    return out[:3], out[3:]


def critic_params(ref):
    return [p for name in ("global", "uav_local", "bs_local") for wb in ref.nets[name] for p in wb]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--net", choices=("quick", "paper"), default="quick")
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--variant", type=int, default=0, choices=(0, 1, 2, 3),
                    help="the C++ step's variant: 0 the reference's products; 1 weight gradients "
                         "from a contiguous transposed copy; 2 width-1 layers elementwise; 3 both")
    ap.add_argument("--out", default="results/bench_critic_step_cpp.json")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.set_flush_denormal(True)
    import bench_learner as bl

    mod = load()
    mod.set_variant(a.variant)
    learner, batch = bl.make("frl", a.net, "default", 128 if a.net == "quick" else 64)
    ref = bl.reference_for(learner)
    b = ref.unpack(batch)
    params = critic_params(ref)
    # 1. the same losses and gradients
    torch.manual_seed(0)
    for p in params:
        p.grad = None
    losses = ref.critic_loss(b)
    losses["loss_critic"].backward()
    want = [p.grad.clone() for p in params]
    torch.manual_seed(0)
    got_losses, got = cpp_step(mod, ref, b)
    worst = max(float((g - w).abs().max() / w.abs().max().clamp_min(1e-12))
                for g, w in zip(got, want))
    for g, w in zip(got, want):
        torch.testing.assert_close(g, w, rtol=1e-4, atol=1e-5)
    for g, key in zip(got_losses, ("loss_global", "loss_local_uav", "loss_local_bs")):
        torch.testing.assert_close(g, losses[key].detach(), rtol=1e-5, atol=1e-6)
    print(f"losses and {len(got)} gradients equal the reference's (worst relative "
          f"difference {worst:.1e})")

    # 2. timed, alternated
    opt = ref.critic_optim

    def reference_steps(k):
        for _ in range(k):
            opt.zero_grad(set_to_none=True)
            ref.critic_loss(b)["loss_critic"].backward()
            opt.step()

    def cpp_steps(k):
        for _ in range(k):
            _, grads = cpp_step(mod, ref, b)
            for p, g in zip(params, grads):
                p.grad = g
            opt.step()

    runs = {"reference": reference_steps, "cpp": cpp_steps}
    for fn in runs.values():
        fn(3)
    times = {k: [] for k in runs}
    for _ in range(a.rounds):
        for k, fn in runs.items():
            t0 = time.perf_counter()
            fn(a.steps)
            times[k].append((time.perf_counter() - t0) / a.steps * 1e3)
    ratios = [r / c for r, c in zip(times["reference"], times["cpp"])]
    out = {"command": " ".join(["python", *sys.argv]), "net": a.net, "threads": a.threads,
           "variant": a.variant,
           "machine": platform.platform(), "cpu_count": os.cpu_count(),
           "torch": torch.__version__, "worst_relative_gradient_difference": worst,
           "ms_per_critic_step": {k: statistics.median(v) for k, v in times.items()},
           "ms_per_critic_step_windows": times, "speedup_per_pair": ratios,
           "speedup": statistics.median(ratios)}
    print(f"critic step, ms (median of {a.rounds} alternated windows of {a.steps}): reference "
          f"{out['ms_per_critic_step']['reference']:.2f}, C++ without autograd "
          f"{out['ms_per_critic_step']['cpp']:.2f}: {out['speedup']:.2f}x (pairs "
          f"{min(ratios):.2f}-{max(ratios):.2f})")
    from uavmec.io import atomic_write_json

    print(f"wrote {atomic_write_json(a.out, out)}")


if __name__ == "__main__":
    main()
