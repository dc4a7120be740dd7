"""Environment throughput benchmark (``make bench``): env-steps/s of every env mode, one run.

Modes (each (mode, B) runs in a fresh subprocess, so the kernel's load and peak memory
are its own):

* ``eager``: ``make_env(batch_size=(B,))``, the default;
* ``compile_slot``: ``make_env(batch_size=(B,), compile_slot=True)``, the fast mode (the
  C++ CPU kernel, :mod:`uavmec.env.cpu_kernel`);
* ``facade`` / ``facade_compiled``: one env behind the Gymnasium facade
  (``uavmec.env.gym.TwoHopAoIGymEnv``, numpy in and out), eager / ``compile_slot``;
* ``interleaved``: eager and ``compile_slot`` at B=4096 in one process, timed windows
  alternated, so that their ratio does not depend on the load drifting between runs;
* ``draws``: at each B the fast mode with each of :data:`DRAWS` (the benchmark's actions
  from torch's generator; from ``env.rand_action``; that and ``rng="splitmix64"``),
  alternated likewise;
* ``ratio``: the fastest variant (``rng="splitmix64"``, ``env.rand_action``) at B = 1 and
  B = 4096 in one process, alternated: the B = 4096 / B = 1 ratio per pair of windows.

The ``compile_slot`` rows run once per ``--draws`` variant (default all three; eager
always draws with torch).

The batched modes step the default scenario (K=15, M=5) with uniform random actions
(``uniform_(-1, 1)``, one pass per action tensor; until 2026-12-21 ``rand() * 2 - 1``, two
more passes) drawn inside the timed loop through ``env.step_and_maybe_reset`` (auto-reset
included); the facade modes call ``step`` with numpy actions and ``reset`` when an
episode is truncated. Warm-up runs past the first reset (``episode_slots + 5``
steps; the kernel is built there), then ``--repeats`` windows of ``--seconds``
are timed: the reported rate is the median window, with the wall-clock rate and
the rate per CPU-second of the process (``time.process_time``, less sensitive to
other processes on a shared machine), and ``os.getloadavg()`` before and after.

Memory traffic: each batched row also gives the bytes that cross the env's
interface per env-step (actions and slot randomness read, state read and
written, every output written: a lower bound on memory traffic), and the run
measures the machine's copy bandwidth (``dst.copy_(src)``, read + write bytes per
second, at the size of one B=4096 step's traffic and at 512 MB), so the distance
of a rate to the bandwidth limit is a number.

Random numbers: every env-step draws uniform numbers from torch's CPU generator (the
env's fading and task arrivals, and this benchmark's actions), which fills them one at a
time; the run measures that generator's rate, so the rate it alone allows is a number too
(``rng_limit``).

Usage: ``python experiments/bench_env.py [--modes eager compile_slot facade facade_compiled
interleaved draws ratio]
[--batches 1 64 1024 4096] [--seconds 2] [--repeats 5] [--threads 1] [--obs-dtype float32]
[--out results/bench_env.json]``; ``--obs-dtype float16|bfloat16`` steps the batched modes
with low-precision observations (``make_env(obs_dtype=...)``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

BATCHES = (1, 64, 1024, 4096)
MODES = ("eager", "compile_slot", "facade", "facade_compiled", "interleaved", "draws", "ratio")
BATCHED = ("eager", "compile_slot")
DRAWS = ("torch", "env", "splitmix64")
"""The fast mode's variants of drawing: ``torch`` (the benchmark's actions from torch's
generator, ``uniform_``; the env's own draws too: the default env), ``env`` (the actions by
``env.rand_action``, the env's counter-based sampler), ``splitmix64`` (that, and the env
built with ``rng="splitmix64"``: every number from counter-based streams)."""
LABELS = {"torch": "compile_slot", "env": "compile_slot+env_draw",
          "splitmix64": "compile_slot+splitmix64"}


def _windows(step, *, seconds: float, repeats: int, check_every: int) -> list[dict]:
    """Time ``repeats`` windows of at least ``seconds``; ``step()`` does one step."""
    out = []
    for _ in range(repeats):
        steps, t0, c0 = 0, time.perf_counter(), time.process_time()
        while True:
            step()
            steps += 1
            if steps % check_every == 0 and time.perf_counter() - t0 >= seconds:
                break
        out.append({"steps": steps, "wall_s": time.perf_counter() - t0,
                    "cpu_s": time.process_time() - c0})
    return out


def interface_bytes(env, td_out) -> int:
    """Bytes per step that cross the env's interface (see the module docstring), all envs."""
    def nbytes(x) -> int:
        return x.numel() * x.element_size()

    envs = max(1, env.batch_size.numel())
    state = sum(nbytes(v) for v in env.state.as_dict().values())
    randomness = 4 * envs * random_numbers_per_env_step(env.cfg)["slot"]  # float32
    outputs = sum(nbytes(v) for v in td_out.get("next").values(True, True))
    actions = nbytes(td_out.get(("uav", "action"))) + nbytes(td_out.get(("bs", "action")))
    return 2 * state + outputs + actions + randomness


def _batched_stepper(batch: int, *, mode: str, device: str, obs_dtype: str = "float32",
                     draw: str = "torch"):
    """``(env, step, warm-up seconds, bytes per step, action-draw seconds per step)`` for a
    batched mode, warmed up.

    The action draw (uniform actions for B envs, part of every timed step) is also timed
    alone, so a step's own cost can be given without it:
    ``draw="torch"`` fills them from torch's generator (``uniform_``), ``draw="env"`` by
    ``env.rand_action`` (the env's counter-based sampler, :mod:`uavmec.env.action_sampler`),
    ``draw="splitmix64"`` by ``env.rand_action`` of an env built with ``rng="splitmix64"``
    (:data:`DRAWS`).
    """
    import torch

    from uavmec import make_env

    env = make_env(batch_size=(batch,), seed=0, device=device,
                   compile_slot=mode == "compile_slot", obs_dtype=obs_dtype,
                   rng="splitmix64" if draw == "splitmix64" else "torch")
    cfg = env.cfg
    gen = torch.Generator(device=device).manual_seed(0)
    td = env.reset()

    def act_torch(td):  # uniform in [-1, 1), one pass per tensor (not rand() * 2 - 1: three)
        td.set(("uav", "action"), torch.empty(batch, cfg.num_uavs, cfg.uav_action_dim,
                                              device=device).uniform_(-1.0, 1.0, generator=gen))
        td.set(("bs", "action"), torch.empty(batch, 1, cfg.bs_action_dim,
                                             device=device).uniform_(-1.0, 1.0, generator=gen))
        return td

    if draw not in DRAWS:
        raise ValueError(f"draw must be one of {DRAWS}, got {draw!r}")
    act = act_torch if draw == "torch" else env.rand_action

    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    t0 = time.perf_counter()
    for _ in range(cfg.episode_slots + 5):  # warm-up past the first reset (and the kernel's build)
        out, td = env.step_and_maybe_reset(act(td))
    sync()
    warmup_s = time.perf_counter() - t0
    bytes_step = interface_bytes(env, out)
    draws = 20
    t0 = time.perf_counter()
    for _ in range(draws):
        act(td)
    sync()
    draw_s = (time.perf_counter() - t0) / draws

    def step():
        nonlocal td
        _, td = env.step_and_maybe_reset(act(td))
        sync()

    return env, step, warmup_s, bytes_step, draw_s


def measure_batched(batch: int, *, mode: str, device: str, seconds: float, repeats: int,
                    obs_dtype: str = "float32", draw: str = "torch") -> dict:
    _, step, warmup_s, bytes_step, draw_s = _batched_stepper(batch, mode=mode, device=device,
                                                             obs_dtype=obs_dtype, draw=draw)
    wins = _windows(step, seconds=seconds, repeats=repeats, check_every=1 if batch >= 1024 else 10)
    out = {"bytes_per_env_step": bytes_step / batch, "warmup_s": warmup_s,
           "action_draw_s_per_step": draw_s, **_summary(wins, batch)}
    step_s = batch / out["env_steps_per_s"]
    out["env_steps_per_s_without_action_draw"] = batch / max(step_s - draw_s, 1e-12)
    return out


def _alternate(steppers: dict, batches: dict[str, int], *, seconds: float,
               repeats: int) -> dict[str, list[dict]]:
    """Windows of each stepper (``batches[name]`` envs) alternated in one process,
    ``repeats`` rounds: every stepper's windows, in order."""
    wins: dict[str, list[dict]] = {name: [] for name in steppers}
    for _ in range(repeats):
        for name, step in steppers.items():
            wins[name] += _windows(step, seconds=seconds, repeats=1,
                                   check_every=1 if batches[name] >= 1024 else 10)
    return wins


def _alternated(steppers: dict, batch: int, *, seconds: float, repeats: int, slow: str,
                ratios: dict[str, str]) -> dict:
    """Windows of each stepper alternated in one process, ``repeats`` rounds: each one's
    summary, and the speed-up of each ``fast`` stepper (``ratios``: its name → the key of its
    speed-up) over ``slow`` per pair of windows and its median (a ratio that load drift
    between two separate runs cannot fake, docs/performance.md)."""
    wins = _alternate(steppers, dict.fromkeys(steppers, batch), seconds=seconds,
                      repeats=repeats)
    out = {name: _summary(w, batch) for name, w in wins.items()}
    for fast, key in ratios.items():
        pairs = [(s["wall_s"] / s["steps"]) / (f["wall_s"] / f["steps"])
                 for s, f in zip(wins[slow], wins[fast])]
        out.update({f"{key}_per_pair": pairs, key: statistics.median(pairs)})
    return out


def measure_interleaved(batch: int, *, device: str, seconds: float, repeats: int) -> dict:
    """Eager and ``compile_slot`` in one process, windows alternated."""
    steppers = {mode: _batched_stepper(batch, mode=mode, device=device)[1] for mode in BATCHED}
    return _alternated(steppers, batch, seconds=seconds, repeats=repeats, slow="eager",
                       ratios={"compile_slot": "compiled_over_eager"})


def measure_draws(batch: int, *, device: str, seconds: float, repeats: int) -> dict:
    """The fast mode with each of :data:`DRAWS`, one process, windows alternated; speed-ups
    over ``torch`` per pair of windows and their medians."""
    steppers = {name: _batched_stepper(batch, mode="compile_slot", device=device, draw=name)[1]
                for name in DRAWS}
    return _alternated(steppers, batch, seconds=seconds, repeats=repeats, slow="torch",
                       ratios={"env": "env_draw_over_torch_draw",
                               "splitmix64": "splitmix64_over_torch_draw"})


def measure_ratio(batch: int, *, device: str, seconds: float, repeats: int,
                  draw: str = "splitmix64") -> dict:
    """The fast mode (``draw``'s variant) at B = 1 and at ``batch`` in one process, windows
    alternated: env-steps/s at ``batch`` over B = 1, per pair of windows and its median
    (issue 8's "≥ 300× B = 1" without the load drifting between two processes)."""
    steppers = {"b1": _batched_stepper(1, mode="compile_slot", device=device, draw=draw)[1],
                "big": _batched_stepper(batch, mode="compile_slot", device=device,
                                        draw=draw)[1]}
    wins = _alternate(steppers, {"b1": 1, "big": batch}, seconds=seconds, repeats=repeats)
    one, big = _summary(wins["b1"], 1), _summary(wins["big"], batch)
    ratios = [(batch * b["steps"] / b["wall_s"]) / (o["steps"] / o["wall_s"])
              for o, b in zip(wins["b1"], wins["big"])]
    return {"draw": draw, "b1": one, "big": big, "ratio_per_pair": ratios,
            "ratio": statistics.median(ratios)}


def measure_facade(*, mode: str, device: str, seconds: float, repeats: int) -> dict:
    import numpy as np

    from uavmec.env.gym import TwoHopAoIGymEnv

    env = TwoHopAoIGymEnv(device=device, compile_slot=(mode == "facade_compiled"))
    rng = np.random.default_rng(0)
    shapes = {key: space.shape for key, space in env.action_space.spaces.items()}
    env.reset(seed=0)

    def step():
        a = {key: rng.uniform(-1.0, 1.0, shape).astype(np.float32)
             for key, shape in shapes.items()}
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()

    t0 = time.perf_counter()
    for _ in range(env.cfg.episode_slots + 5):
        step()
    warmup_s = time.perf_counter() - t0
    wins = _windows(step, seconds=seconds, repeats=repeats, check_every=10)
    return {"warmup_s": warmup_s, **_summary(wins, 1)}


def _summary(wins: list[dict], batch: int) -> dict:
    wall = [batch * w["steps"] / w["wall_s"] for w in wins]
    cpu = [batch * w["steps"] / w["cpu_s"] for w in wins]
    return {"env_steps_per_s": statistics.median(wall),
            "env_steps_per_cpu_s": statistics.median(cpu),
            "ms_per_step": 1e3 / statistics.median(wall) * batch,
            "windows": [{**w, "env_steps_per_s": r} for w, r in zip(wins, wall)],
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def random_numbers_per_env_step(cfg) -> dict[str, int]:
    """Uniform numbers one env-step draws: ``slot`` (the env's own, ``draw_slot_randomness``:
    fading ``M·L`` if on, new tasks ``2·K``) and ``bench_actions`` (this benchmark's uniform
    actions, ``M·A_U + A_B``)."""
    slot = (cfg.num_uavs * cfg.hop2_subcarriers if cfg.fading else 0) + 2 * cfg.num_devices
    return {"slot": slot, "bench_actions": cfg.num_uavs * cfg.uav_action_dim + cfg.bs_action_dim}


def _numbers_rate(draw, *, threads: int, numbers: int, seconds: float) -> dict:
    """Numbers per second of ``draw()`` (``numbers`` per call), median of 5 windows."""
    import torch

    torch.set_num_threads(threads)
    draw()
    rates = []
    for _ in range(5):
        reps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / 5:
            draw()
            reps += 1
        rates.append(numbers * reps / (time.perf_counter() - t0))
    return {"numbers": numbers, "threads": threads, "numbers_per_s": statistics.median(rates),
            "loadavg": os.getloadavg()}


def rng_rate(*, threads: int, numbers: int, seconds: float = 1.0) -> dict:
    """Measured ``torch.rand(numbers, generator=g)`` rate (torch's CPU generator, what the env
    and this benchmark draw with), numbers per second, median of 5 windows."""
    import torch

    gen = torch.Generator().manual_seed(0)
    return _numbers_rate(lambda: torch.rand(numbers, generator=gen), threads=threads,
                         numbers=numbers, seconds=seconds)


def sampler_rate(*, threads: int, numbers: int, seconds: float = 1.0) -> dict:
    """Measured rate of ``env.rand_action``'s sampler (a
    :class:`uavmec.env.action_sampler.CounterStream`, the C++ loop on the CPU), numbers per
    second, median of 5 windows."""
    from uavmec.env.action_sampler import ACTIONS, CounterStream

    stream = CounterStream(0, ACTIONS)
    return _numbers_rate(lambda: stream.rand((numbers,), low=-1.0, high=1.0), threads=threads,
                         numbers=numbers, seconds=seconds)


def copy_bandwidth(*, threads: int, sizes_mb: tuple[float, ...], seconds: float = 1.0) -> list[dict]:
    """Measured ``dst.copy_(src)`` bandwidth, (read + written) bytes / s, median of 5 windows."""
    import torch

    torch.set_num_threads(threads)
    rows = []
    for mb in sizes_mb:
        n = int(mb * 2**20) // 4
        src, dst = torch.rand(n), torch.empty(n)
        dst.copy_(src)
        rates = []
        for _ in range(5):
            reps, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < seconds / 5:
                dst.copy_(src)
                reps += 1
            rates.append(2 * 4 * n * reps / (time.perf_counter() - t0))
        rows.append({"size_mb": mb, "threads": threads, "gb_per_s": statistics.median(rates) / 1e9,
                     "loadavg": os.getloadavg()})
    return rows


def single(a: argparse.Namespace) -> dict:
    import torch

    torch.set_num_threads(a.threads)
    load0 = os.getloadavg()
    if a.mode == "interleaved":
        row = measure_interleaved(a.single, device=a.device, seconds=a.seconds,
                                  repeats=a.repeats)
    elif a.mode == "draws":
        row = measure_draws(a.single, device=a.device, seconds=a.seconds, repeats=a.repeats)
    elif a.mode == "ratio":
        row = measure_ratio(a.single, device=a.device, seconds=a.seconds, repeats=a.repeats)
    elif a.mode in BATCHED:
        row = measure_batched(a.single, mode=a.mode, device=a.device, seconds=a.seconds,
                              repeats=a.repeats, obs_dtype=a.obs_dtype, draw=a.draw)
    else:
        row = measure_facade(mode=a.mode, device=a.device, seconds=a.seconds, repeats=a.repeats)
    draw = {"draw": a.draw} if a.mode in BATCHED else {}
    return {"mode": a.mode, "batch": a.single, "obs_dtype": a.obs_dtype, **draw, **row,
            "loadavg_before": load0,
            "loadavg_after": os.getloadavg()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--modes", nargs="*", default=list(MODES), choices=MODES)
    p.add_argument("--compile", action="store_true",
                   help="shorthand for --modes compile_slot (the older flag)")
    p.add_argument("--seconds", type=float, default=2.0, help="seconds per timed window")
    p.add_argument("--repeats", type=int, default=5, help="timed windows (the median is reported)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (1: on 2 cores shared with other work, 2 threads measured "
                        "3-10x slower, OpenMP waiting for a descheduled thread)")
    p.add_argument("--batches", type=int, nargs="*", default=list(BATCHES))
    p.add_argument("--single", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--mode", default="eager", choices=MODES, help=argparse.SUPPRESS)
    p.add_argument("--draw", default="torch", choices=DRAWS, help=argparse.SUPPRESS)
    p.add_argument("--draws", nargs="+", default=list(DRAWS), choices=DRAWS,
                   help="the fast mode's draws, each a row: 'torch' (the actions from torch's "
                        "generator, uniform_), 'env' (env.rand_action, the counter-based "
                        "sampler), 'splitmix64' (that, and make_env(rng='splitmix64')); eager "
                        "rows always draw with torch")
    from uavmec.env.two_hop import OBS_DTYPES

    p.add_argument("--obs-dtype", default="float32", choices=tuple(OBS_DTYPES),
                   help="make_env's obs_dtype for the batched modes (observations and state)")
    p.add_argument("--out", default="results/bench_env.json")
    a = p.parse_args()
    if a.compile:
        a.mode = "compile_slot" if a.single is not None else a.mode
        a.modes = ["compile_slot"]
    if a.single is not None:
        print(json.dumps(single(a)))
        return
    command = " ".join(shlex.quote(x) for x in [Path(sys.executable).name, *sys.argv])
    rows = []
    for mode in a.modes:
        batches = (a.batches if mode in (*BATCHED, "draws") else [4096]
                   if mode in ("interleaved", "ratio")
                   else [1])
        runs = [(b, d) for d in (a.draws if mode == "compile_slot" else ["torch"])
                for b in batches]
        for b, draw in runs:
            cmd = [sys.executable, __file__, "--single", str(b), "--mode", mode, "--device",
                   a.device, "--seconds", str(a.seconds), "--repeats", str(a.repeats),
                   "--threads", str(a.threads), "--obs-dtype", a.obs_dtype, "--draw", draw]
            res = subprocess.run(cmd, capture_output=True, text=True)
            if res.returncode != 0:
                print(f"{mode} B={b} failed:\n{res.stderr[-2000:]}", file=sys.stderr, flush=True)
                continue
            r = json.loads(res.stdout.strip().splitlines()[-1])
            rows.append(r)
            if mode == "ratio":
                print(f"ratio            B={b:5d}  fast mode ({LABELS[r['draw']]}) "
                      f"{r['big']['env_steps_per_s']:10,.0f} env-steps/s, at B=1 "
                      f"{r['b1']['env_steps_per_s']:8,.0f}: {r['ratio']:.0f}x (median of "
                      f"pairs, range {min(r['ratio_per_pair']):.0f}-"
                      f"{max(r['ratio_per_pair']):.0f})  load {r['loadavg_before'][0]:.2f}",
                      flush=True)
                continue
            if mode == "draws":
                print(f"draws            B={b:5d}  torch's draw "
                      f"{r['torch']['env_steps_per_s']:10,.0f}, env.rand_action "
                      f"{r['env']['env_steps_per_s']:10,.0f}, + rng=splitmix64 "
                      f"{r['splitmix64']['env_steps_per_s']:10,.0f} env-steps/s: "
                      f"{r['env_draw_over_torch_draw']:.2f}x, "
                      f"{r['splitmix64_over_torch_draw']:.2f}x (medians of pairs)  "
                      f"load {r['loadavg_before'][0]:.2f}", flush=True)
                continue
            if mode == "interleaved":
                print(f"interleaved      B={b:5d}  eager {r['eager']['env_steps_per_s']:10,.0f}, "
                      f"compile_slot {r['compile_slot']['env_steps_per_s']:10,.0f} env-steps/s: "
                      f"compiled/eager {r['compiled_over_eager']:.2f}x (median of pairs)  "
                      f"load {r['loadavg_before'][0]:.2f}", flush=True)
                continue
            extra = (f"  {r['bytes_per_env_step']:7.0f} B/env-step, "
                     f"{r['env_steps_per_s_without_action_draw']:12,.0f} without the action draw"
                     if "bytes_per_env_step" in r else "")
            label = LABELS[r["draw"]] if mode == "compile_slot" else mode
            print(f"{label:16s} B={b:5d}  {r['env_steps_per_s']:12,.0f} env-steps/s  "
                  f"({r['env_steps_per_cpu_s']:12,.0f} per CPU-s)  {r['ms_per_step']:8.3f} ms/step"
                  f"{extra}  load {r['loadavg_before'][0]:.2f}", flush=True)
    bw = copy_bandwidth(threads=a.threads, sizes_mb=(32.0, 512.0)) if a.device == "cpu" else []
    for r in bw:
        print(f"copy bandwidth {r['size_mb']:6.0f} MB: {r['gb_per_s']:6.1f} GB/s (read + write)")
    from uavmec.env.config import EnvConfig

    draws = random_numbers_per_env_step(EnvConfig())
    rng = (rng_rate(threads=a.threads, numbers=4096 * sum(draws.values()))
           if a.device == "cpu" else None)
    if rng is not None:
        print(f"torch.rand: {1e9 / rng['numbers_per_s']:.2f} ns/number at "
              f"{rng['numbers']:,} numbers per call")
    sampler = (sampler_rate(threads=a.threads, numbers=4096 * draws["bench_actions"])
               if a.device == "cpu" and set(a.draws) - {"torch"} else None)
    if sampler is not None:
        print(f"env.rand_action's sampler: {1e9 / sampler['numbers_per_s']:.2f} ns/number at "
              f"{sampler['numbers']:,} numbers per call")
    summary = {"command": command, "device": a.device, "threads": a.threads,
               "machine": platform.platform(), "processor": platform.processor() or None,
               "cpu_count": os.cpu_count(), "python": platform.python_version(),
               "torch": __import__("torch").__version__,
               "note": "shared machine: rates are wall-clock medians with the load average "
                       "recorded per row; env_steps_per_cpu_s is less sensitive to load",
               "copy_bandwidth": bw, "rng": rng, "action_sampler": sampler,
               "random_numbers_per_env_step": draws,
               "rows": rows, "ratios_4096_over_1": {}, "bandwidth_limit": {}, "rng_limit": {}}
    for mode, draw in [("eager", "torch")] + [("compile_slot", d) for d in DRAWS]:
        rate = {r["batch"]: r for r in rows
                if r["mode"] == mode and r.get("draw", "torch") == draw}
        mode = LABELS[draw] if mode == "compile_slot" else mode
        if 1 in rate and 4096 in rate:
            ratio = rate[4096]["env_steps_per_s"] / rate[1]["env_steps_per_s"]
            summary["ratios_4096_over_1"][mode] = ratio
            print(f"{mode}: B=4096 / B=1 = {ratio:.0f}x  (target ≥ 300x and ≥ 500,000 "
                  f"env-steps/s at B=4096 in the fastest mode)")
        if 4096 in rate and bw:
            r, peak = rate[4096], max(x["gb_per_s"] for x in bw) * 1e9
            summary["bandwidth_limit"][mode] = {
                "bytes_per_env_step": r["bytes_per_env_step"],
                "env_steps_per_s_at_copy_bandwidth": peak / r["bytes_per_env_step"],
                "fraction_of_bandwidth_used": r["env_steps_per_s"] * r["bytes_per_env_step"] / peak,
            }
            lim = summary["bandwidth_limit"][mode]
            print(f"{mode}: {r['bytes_per_env_step']:.0f} B/env-step at the interface → the copy "
                  f"bandwidth allows {lim['env_steps_per_s_at_copy_bandwidth']:,.0f} env-steps/s; "
                  f"measured uses {100 * lim['fraction_of_bandwidth_used']:.1f}% of it")
        if 4096 in rate and rng is not None and draw == "torch":
            r, per_s = rate[4096], rng["numbers_per_s"]
            total = sum(draws.values())
            summary["rng_limit"][mode] = {
                "env_steps_per_s_at_rng_rate": per_s / total,
                "env_steps_per_s_at_rng_rate_slot_only": per_s / draws["slot"],
                "fraction_of_step_drawing": r["env_steps_per_s"] * total / per_s,
            }
            lim = summary["rng_limit"][mode]
            print(f"{mode}: {total} uniform numbers/env-step ({draws['slot']} the env's, "
                  f"{draws['bench_actions']} the benchmark's actions) → torch's generator alone "
                  f"allows {lim['env_steps_per_s_at_rng_rate']:,.0f} env-steps/s "
                  f"({lim['env_steps_per_s_at_rng_rate_slot_only']:,.0f} for the env's own); "
                  f"drawing is {100 * lim['fraction_of_step_drawing']:.0f}% of the measured step")
        if 4096 in rate and rng is not None and sampler is not None and draw != "torch":
            r = rate[4096]
            slot_rate = rng["numbers_per_s"] if draw == "env" else sampler["numbers_per_s"]
            per_env_step = (draws["slot"] / slot_rate
                            + draws["bench_actions"] / sampler["numbers_per_s"])
            summary["rng_limit"][mode] = {
                "env_steps_per_s_at_rng_rate": 1.0 / per_env_step,
                "fraction_of_step_drawing": r["env_steps_per_s"] * per_env_step,
            }
            lim = summary["rng_limit"][mode]
            source = "torch's generator" if draw == "env" else "the sampler"
            print(f"{mode}: the env's {draws['slot']} numbers/env-step from {source} and "
                  f"the {draws['bench_actions']} action numbers from the sampler allow "
                  f"{lim['env_steps_per_s_at_rng_rate']:,.0f} env-steps/s; drawing is "
                  f"{100 * lim['fraction_of_step_drawing']:.0f}% of the measured step")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summary, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
