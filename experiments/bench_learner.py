"""Gradient-update throughput of the learners (a benchmark, not a test).

Times ``Learner.update`` (one critic step each; actor steps, soft updates and federation
as scheduled) on a replay-shaped synthetic batch of the default scenario and prints
updates per second for each (algorithm, network size) asked for.

``--learning`` picks the learner options: ``default`` (``make_learner``'s own defaults:
MLP actors and critics, what the bench measured before the learning work), ``quick``
(``conf/learning/cpu.yaml``, the quick profile's track: device critic, cell move head,
n-step, …: what ``make train`` runs) or ``quick_prior`` (``conf/learning/cpu_prior.yaml``:
the greedy prior's residual). The critic warm-up is skipped, so actor steps are
timed too.

Usage::

    python experiments/bench_learner.py [--algo frl maddpg] [--net quick paper]
        [--learning default|quick|quick_prior] [--batch N] [--seconds 10] [--threads 1]
        [--json] [--breakdown U] [--reference] [--compile] [--out results/bench_learner.json]

``--reference`` (FRL, ``--learning default``) also times the plain-PyTorch FRL update of
``tests/reference_learner.py`` on the same batch, from the same weights, in the same run,
interleaved with the learner (``--repeats`` rounds of each, the median kept), and adds
``reference_updates_per_s`` and ``speedup`` (learner / reference) to the row. That module is
the test oracle of ``tests/test_reference_learner.py``, loaded by path: the baseline timed is
the implementation the tests check, and the package does not ship it.

The committed records: ``results/bench_learner.json`` (the command without options) and
``results/bench_learner_reference.json`` (``--algo frl --net quick --reference --seconds 60
--repeats 10 --out results/bench_learner_reference.json``); a new run overwrites them.

``--compile`` times the learner with ``compile_update=True`` (both losses through
``torch.compile``; compiled during the warm-up, which is not timed).

``--breakdown U`` also times the parts of U updates (loss methods, each optimizer step
with its backward pass, the soft update; ms per update; nested methods are inside their
callers). ``--json`` prints the whole result as one JSON line last (``rows[i].updates_per_s``); the
result is also written to ``--out`` (atomically) unless ``--out ''``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any, Callable

import torch

from uavmec.env.config import EnvConfig
from uavmec.sweeps.figures import machine_description
from uavmec.sweeps.runs import code_version
from uavmec.objectives.common import fake_batch
from uavmec.training.learner import make_learner

ROOT = Path(__file__).resolve().parents[1]
NETS = {
    "quick": {"actor_hidden": [128, 128], "local_critic_hidden": [128, 128],
              "global_critic_hidden": [128, 128]},
    "paper": {"actor_hidden": [2048, 1024, 512], "local_critic_hidden": [1024, 512],
              "global_critic_hidden": [2048, 1024]},
}
BATCH = {"quick": 128, "paper": 64}
LEARNING = ("default", "quick", "quick_prior")


def learner_options(algo: str, learning: str) -> tuple[EnvConfig, dict[str, Any]]:
    """``(env config, make_learner keywords)`` of ``learning`` for ``algo`` (module docstring)."""
    cfg = EnvConfig()
    if learning == "default":
        return cfg, {}
    from uavmec.training.config import options_of, yaml_values
    from uavmec.training.loop import learner_keywords, training_env_config

    track = {"quick": "cpu", "quick_prior": "cpu_prior"}[learning]
    resolved = options_of({"name": algo}, yaml_values("learning", track))  # as uavmec.train does
    cfg = training_env_config(cfg, resolved)
    _, hyper = learner_keywords(resolved)
    hyper["critic_warmup"] = 0
    return cfg, hyper


PARTS = ("critic_loss", "global_target", "target_values", "smoothed_target_actions",
         "target_policy_actions", "actor_loss", "online_actions")
"""Loss methods timed by ``--breakdown`` (those the loss has; nested ones are included in
their callers' times)."""


def _timed(obj: Any, name: str, times: dict[str, float],
           label: Callable[..., str] | None = None) -> None:
    """Wrap ``obj.name`` so that its wall time accumulates in ``times[label(*args)]``
    (``times[name]`` without ``label``)."""
    inner = getattr(obj, name)

    def timed(*args, **kw):
        t0 = time.perf_counter()
        try:
            return inner(*args, **kw)
        finally:
            key = label(*args) if label is not None else name
            times[key] = times.get(key, 0.0) + time.perf_counter() - t0

    setattr(obj, name, timed)


def breakdown(learner: Any, batch: Any, updates: int) -> dict[str, float]:
    """Milliseconds per update spent in each part (loss methods, the two optimizer steps
    with their backward passes, the soft update), over ``updates`` updates."""
    times: dict[str, float] = {}
    for name in PARTS:
        if hasattr(learner.loss, name):
            _timed(learner.loss, name, times)
    _timed(learner, "_step", times, label=lambda optim, loss: "backward_step_critic"
           if optim is learner.critic_optim else "backward_step_actor")
    _timed(learner.target_updater, "step", times, label=lambda: "soft_update")
    t0 = time.perf_counter()
    for _ in range(updates):
        learner.update(batch)
    times["update"] = time.perf_counter() - t0
    return {k: 1e3 * v / updates for k, v in times.items()}


def make(algo: str, net: str, learning: str, batch_size: int,
         compile_update: bool = False) -> tuple[Any, Any]:
    """A fresh learner and its synthetic batch."""
    cfg, hyper = learner_options(algo, learning)
    hyper["compile_update"] = compile_update
    gen = torch.Generator().manual_seed(0)
    batch = fake_batch(cfg, batch_size, generator=gen)
    learner = make_learner(algo, cfg, net=NETS[net], seed=0, **hyper)
    if learner.prior is not None:  # a residual actor also reads the prior's actions
        for group in ("uav", "bs"):
            action = batch.get((group, "action"))
            for key in ((group, "prior_action"), ("next", group, "prior_action")):
                batch.set(key, torch.rand(action.shape, generator=gen) * 2.0 - 1.0)
    return learner, batch


def measure(learner: Any, batch: Any, seconds: float) -> float:
    """Updates per second of ``learner`` on ``batch``, after two warm-up updates."""
    for _ in range(2):
        learner.update(batch)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds or n < 3:
        learner.update(batch)
        n += 1
    return n / (time.perf_counter() - t0)


def reference_for(learner: Any) -> Any:
    """The plain-PyTorch FRL update (``tests/reference_learner.py``, the test oracle) from
    ``learner``'s weights and schedule."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("reference_learner",
                                                  ROOT / "tests" / "reference_learner.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fed = learner.federation
    ref = mod.ReferenceFRL.from_loss(learner.loss, policy_delay=learner.policy_delay,
                                     federation_every=fed.every if fed is not None else 0,
                                     federation_weight=fed.weight if fed is not None else 0.5)
    ref.tau = learner.tau
    return ref


def measure_pair(learner: Any, reference: Any, batch: Any, seconds: float,
                 repeats: int) -> tuple[float, float]:
    """Median updates/s of ``learner`` and ``reference``, measured in ``repeats`` interleaved
    rounds of ``seconds / repeats`` each (so that a change of machine load hits both)."""
    ours, theirs = [], []
    for _ in range(repeats):
        ours.append(measure(learner, batch, seconds / repeats))
        theirs.append(measure(reference, batch, seconds / repeats))
    return float(torch.tensor(ours).median()), float(torch.tensor(theirs).median())


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--algo", nargs="+", choices=("frl", "maddpg"), default=["frl", "maddpg"])
    p.add_argument("--net", nargs="+", choices=tuple(NETS), default=list(NETS))
    p.add_argument("--learning", choices=LEARNING, default="default")
    p.add_argument("--batch", type=int, default=None, help="default: 128 (quick), 64 (paper)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--json", action="store_true", help="print the result as one JSON line last")
    p.add_argument("--breakdown", type=int, default=0, metavar="U",
                   help="also time the parts of U updates (ms per update)")
    p.add_argument("--reference", action="store_true",
                   help="also time the plain-PyTorch FRL reference (FRL, --learning default)")
    p.add_argument("--compile", action="store_true",
                   help="the learner with compile_update=True (torch.compile of both losses)")
    p.add_argument("--repeats", type=int, default=5,
                   help="interleaved rounds with --reference (median)")
    p.add_argument("--out", default="results/bench_learner.json")
    a = p.parse_args(argv)
    if a.batch is not None and a.batch < 1:
        p.error(f"--batch must be ≥ 1, got {a.batch}")
    if a.threads < 1 or a.seconds <= 0:
        p.error(f"--threads must be ≥ 1 and --seconds > 0, got {a.threads}, {a.seconds}")
    if a.reference and (a.learning != "default" or a.algo != ["frl"]):
        p.error("--reference exists for --algo frl --learning default only")
    if a.repeats < 1:
        p.error(f"--repeats must be ≥ 1, got {a.repeats}")
    torch.set_num_threads(a.threads)
    rows = []
    for net in a.net:
        for algo in a.algo:
            batch = a.batch or BATCH[net]
            learner, data = make(algo, net, a.learning, batch, compile_update=a.compile)
            row = {"net": net, "algo": algo, "learning": a.learning, "batch": batch,
                   "compile_update": a.compile}
            if a.reference:
                rate, ref_rate = measure_pair(learner, reference_for(learner), data, a.seconds,
                                              a.repeats)
                row.update(reference_updates_per_s=ref_rate, speedup=rate / ref_rate)
            else:
                rate = measure(learner, data, a.seconds)
            row["updates_per_s"] = rate
            print(f"{net:6s} {algo:7s} {a.learning:11s} batch {batch:4d}: {rate:8.2f} updates/s"
                  + (f"  (reference {ref_rate:.2f}/s, ×{rate / ref_rate:.2f})"
                     if a.reference else ""), flush=True)
            if a.breakdown:  # the same learner, warmed up by the measurement
                row["ms_per_update"] = breakdown(learner, data, a.breakdown)
                for part, ms in row["ms_per_update"].items():
                    print(f"    {part:26s} {ms:8.1f} ms/update", flush=True)
            rows.append(row)
    result = {"threads": a.threads, "seconds": a.seconds, "rows": rows,
              "commit": code_version(ROOT), "machine": machine_description(),
              "load_avg": list(os.getloadavg()),
              "command": "python experiments/bench_learner.py " + " ".join(argv or [])}
    if a.out:
        from uavmec.io import atomic_write_json

        atomic_write_json(ROOT / a.out, result)  # an absolute --out stays as it is
    if a.json:
        print(json.dumps(result))
    return result


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
