"""Reproduce every figure of SPEC §13 (``make reproduce-figures [PROFILE=quick|paper|smoke]``).

Usage::

    python experiments/reproduce_figures.py profile=quick [n_jobs=2] [experiments=fig1_rewards,...]
        [aggregate_only=true] [results_dir=results] [figures_dir=figures] [docs=docs/results.md]
        [force=true]                     # overwrite a page that names more records than found
        [<hydra override> ...]           # e.g. seed=0,1 or env.fading=false, passed to every sweep

0. reads the profile's reproduction settings, ``conf/reproduce/<profile>.yaml``, when it
   exists: its output folders (``outputs:``; the smoke profile writes under
   ``outputs/reproduce-smoke/``, never the committed ``figures/`` and ``docs/results.md``),
   overrides for every sweep (``overrides:``) and per experiment (``experiments:``),
   e.g. fewer seeds or axis values; command-line options and overrides win;
1. expands every experiment (``conf/experiment/*.yaml``) into its jobs and their cache
   keys, so bad values are refused before any work and the total is known;
2. runs each experiment's multirun as a subprocess,
   ``python -m uavmec.sweep -m +experiment=<name> profile=<profile>`` (Hydra's joblib
   launcher, ``n_jobs`` in parallel), logging to ``<results_dir>/logs/``, largest
   experiment first, so that an experiment whose runs were all run by earlier ones
   (fig. 1's are fig. 6's, fig. 2's are fig. 3's) is only indexed, without a sweep
   (as is every finished run of the plan, also with ``aggregate_only=true``);
3. shows one progress bar over the unique runs of all experiments, advancing as records
   appear under ``<results_dir>/records/``;
4. aggregates: ``<figures_dir>/<experiment>.png|pdf`` and the results page ``docs``.

``aggregate_only=true`` (``make figures``) trains nothing: it rebuilds every figure and
table from the records found. Every run an experiment expects without a record is counted
and named as missing; if an experiment would be drawn from fewer records than the existing
results page names, nothing is written (``force=true`` overwrites). Interrupting it (or a crash) loses nothing finished: run it
again and it resumes, an unfinished training run continuing from its checkpoint.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = {"results_dir": "results", "figures_dir": "figures", "docs": "docs/results.md"}
"""Output folders of a profile without ``conf/reproduce/<profile>.yaml`` (quick, paper)."""
OPTIONS = {"profile": "quick", "n_jobs": "2", "experiments": "all", "aggregate_only": "false",
           "results_dir": None, "figures_dir": None, "docs": None, "poll_s": "2",
           "force": "false"}


def override_key(line: str) -> str:
    """The key an override sets: ``seed`` for ``seed=0,1``, ``algo.prior`` for ``+algo.prior=x``."""
    return line.partition("=")[0].lstrip("+~")


def merge_overrides(*lists: Sequence[str]) -> list[str]:
    """Concatenate override lists, a later override replacing an earlier one of the same key."""
    out: dict[str, str] = {}
    for lines in lists:
        for line in lines:
            out.pop(override_key(line), None)
            out[override_key(line)] = line
    return list(out.values())


def reproduce_settings(profile: str) -> dict[str, Any]:
    """``conf/reproduce/<profile>.yaml`` as ``{"outputs": {...}, "overrides": [...],
    "experiments": {name: [...]}}`` (empty parts where the file or a part is absent)."""
    from omegaconf import OmegaConf

    path = ROOT / "conf" / "reproduce" / f"{profile}.yaml"
    node = OmegaConf.to_container(OmegaConf.load(path)) if path.is_file() else {}
    unknown = set(node) - {"outputs", "overrides", "experiments"}
    if unknown:
        raise SystemExit(f"error: {path.name}: unknown key `{sorted(unknown)[0]}` "
                         "(valid: outputs, overrides, experiments)")
    outputs = dict(node.get("outputs") or {})
    bad = set(outputs) - set(OUTPUTS)
    if bad:
        raise SystemExit(f"error: {path.name}: unknown output `{sorted(bad)[0]}` "
                         f"(valid: {', '.join(OUTPUTS)})")
    def lines(items: Any, where: str) -> list[str]:
        out = list(items or ())
        bad = [o for o in out if not isinstance(o, str) or "=" not in o]
        if bad:  # e.g. [env.num_devices=9,18] unquoted: YAML reads two items
            raise SystemExit(f"error: {path.name}: {where}: `{bad[0]}` is not a key=value "
                             "override (quote overrides that contain commas)")
        return out

    return {"outputs": outputs, "overrides": lines(node.get("overrides"), "overrides"),
            "experiments": {str(k): lines(v, f"experiments.{k}")
                            for k, v in (node.get("experiments") or {}).items()}}


def parse(argv: list[str]) -> tuple[dict[str, str], list[str]]:
    """Own ``key=value`` options and the Hydra overrides passed through to every sweep."""
    opts, passthrough = dict(OPTIONS), []
    for a in argv:
        key, eq, value = a.partition("=")
        if not eq:
            raise SystemExit(f"error: expected key=value, got `{a}` (see the module docstring)")
        if key in opts:
            opts[key] = value
        else:
            passthrough.append(a)
    for flag in ("aggregate_only", "force"):
        if opts[flag].lower() not in ("true", "false"):
            raise SystemExit(f"error: `{flag}` must be true or false, got `{opts[flag]}`")
    if not opts["n_jobs"].lstrip("-").isdigit():
        raise SystemExit(f"error: `n_jobs` must be an integer, got `{opts['n_jobs']}`")
    return opts, passthrough


def resolve_outputs(opts: dict[str, str | None], settings: Mapping[str, Any]) -> dict[str, str]:
    """``opts`` with each output folder given on the command line, else the profile's, else
    :data:`OUTPUTS` (``docs=`` empty: no results page)."""
    out = dict(opts)
    for key, default in OUTPUTS.items():
        if out.get(key) is None:
            out[key] = settings["outputs"].get(key, default)
    return out


def _show(path: str | os.PathLike) -> str:
    """``path`` relative to the repository root when inside it."""
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _tail(path: Path, n: int = 25) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return ""


def python_for(extras: set[str]) -> str | None:
    """An interpreter that has every optional extra in ``extras`` (a baseline's framework,
    e.g. ``benchmarl``): this one, else the repository's ``.venv-<extra>`` (``make
    setup-<extra>``); None if there is none."""
    import importlib.util

    if all(importlib.util.find_spec(e) is not None for e in extras):
        return sys.executable
    if len(extras) == 1:
        venv = ROOT / f".venv-{next(iter(extras))}" / "bin" / "python"
        if venv.is_file():
            return str(venv)
    return None


def needed_extras(jobs: Sequence[Any], done: set[str]) -> set[str]:
    """The extras the unfinished baseline jobs of ``jobs`` need (:mod:`uavmec.registry`)."""
    from uavmec import registry

    return {registry.BASELINES[j.spec.algo].extra for j in jobs
            if j.spec.kind == "baseline" and j.key not in done}


def run_sweep(name: str, opts: dict[str, str], overrides: list[str], keys: set[str],
              store, bar, log: Path, python: str = sys.executable) -> int:
    """One experiment's multirun as a subprocess (``python``: the interpreter); advances
    ``bar`` as records appear."""
    cmd = [python, "-m", "uavmec.sweep", "-m", f"+experiment={name}",
           f"profile={opts['profile']}", f"hydra.launcher.n_jobs={opts['n_jobs']}",
           f"results_dir={opts['results_dir']}", *overrides]
    env = dict(os.environ, WANDB_MODE=os.environ.get("WANDB_MODE", "disabled"),
               HYDRA_FULL_ERROR="1")
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as fh:
        fh.write("$ " + " ".join(cmd) + "\n")
        fh.flush()
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)
        try:
            while proc.poll() is None:
                time.sleep(float(opts["poll_s"]))
                done = len(keys & store.done_keys())
                if done != bar.n:
                    bar.update(done - bar.n)
        except BaseException:
            os.killpg(proc.pid, signal.SIGTERM)  # our own child's process group
            proc.wait()
            raise
    bar.update(len(keys & store.done_keys()) - bar.n)
    return proc.returncode


def _command(argv: list[str] | None) -> str:
    args = " ".join(sys.argv[1:] if argv is None else argv)
    return f"python experiments/reproduce_figures.py {args}".rstrip()


def _terminate(signum: int, frame) -> None:
    raise SystemExit(128 + signum)  # unwinds through run_sweep, which stops the sweep


def main(argv: list[str] | None = None) -> int:
    opts, passthrough = parse(sys.argv[1:] if argv is None else argv)
    settings = reproduce_settings(opts["profile"])
    opts = resolve_outputs(opts, settings)
    if argv is None:
        signal.signal(signal.SIGTERM, _terminate)
    t0 = time.perf_counter()
    from tqdm.auto import tqdm

    from uavmec.sweeps.figures import (EXPERIMENTS, FewerRecords, NoRecords, aggregate,
                                        expected_runs, summary_lines)
    from uavmec.sweeps.runs import ResultStore, expand_experiment

    names = list(EXPERIMENTS) if opts["experiments"] == "all" else opts["experiments"].split(",")
    unknown = [n for n in [*names, *settings["experiments"]] if n not in EXPERIMENTS]
    if unknown:
        print(f"error: unknown experiment `{unknown[0]}`; choices: {', '.join(EXPERIMENTS)}",
              file=sys.stderr)
        return 2
    store = ResultStore(Path(opts["results_dir"]))
    profile = opts["profile"]
    overrides = {n: merge_overrides(settings["overrides"], settings["experiments"].get(n, ()),
                                    passthrough) for n in names}
    try:
        plan = {n: expand_experiment(n, [f"profile={profile}", *overrides[n]]) for n in names}
    except Exception as err:  # Hydra composition or a refused value: before any work
        print(f"error: {err}", file=sys.stderr)
        return 2
    jobs = {j.key: j for js in plan.values() for j in js}
    keys = set(jobs)
    # the index label: <profile name>-<hash of the resolved profile node>
    label = next(iter(jobs.values())).spec.profile_name if jobs else profile
    cached = keys & store.done_keys()
    trained = sum(j.spec.kind != "heuristic" for j in jobs.values())
    todo_trained = sum(j.spec.kind != "heuristic" for k, j in jobs.items() if k not in cached)
    print(f"profile {label}: {sum(map(len, plan.values()))} jobs in {len(names)} experiments, "
          f"{len(keys)} unique runs ({trained} trained, {len(keys) - trained} heuristic "
          f"evaluations); {len(cached)} cached, {todo_trained} trainings to run")
    failures: list[tuple[str, Path]] = []
    pythons: dict[str, str] = {}
    if opts["aggregate_only"].lower() != "true":
        for name in names:  # an experiment of another framework's baselines: before any work
            extras = needed_extras(plan[name], cached)
            python = python_for(extras) if extras else sys.executable
            if python is None:
                extra = ", ".join(sorted(extras))
                print(f"error: {name}: its unfinished runs are trained by `{extra}`, which this "
                      f"Python lacks and no .venv-{extra} provides: `make setup-{extra}`, or "
                      f"leave it out (experiments=…)", file=sys.stderr)
                return 2
            pythons[name] = python
        stamp = time.strftime("%Y%m%d-%H%M%S")
        # largest first: a smaller experiment whose runs it shares is then only indexed
        order = sorted(names, key=lambda n: -len({j.key for j in plan[n]}))
        with tqdm(total=len(keys), initial=len(cached), unit="run", desc="reproduce",
                  dynamic_ncols=True) as bar:
            for name in order:
                if {j.key for j in plan[name]} <= store.done_keys():
                    continue  # every run cached: indexed below without starting a sweep
                bar.set_postfix_str(name)
                log = store.root / "logs" / f"{stamp}-{profile}-{name}.log"
                rc = run_sweep(name, opts, overrides[name], keys, store, bar, log,
                               python=pythons[name])
                if rc != 0:
                    failures.append((name, log))
                    bar.write(f"{name}: sweep failed (exit {rc}); log {_show(log)}\n{_tail(log)}")
    done = store.done_keys()
    computed = len((keys & done) - cached)
    for name, js in plan.items():  # (re)index every finished run of the plan
        for j in js:
            if j.key in done:
                store.add_to_index(j.spec.profile_name, name, j.key,
                                   {"label": j.spec.label(), "overrides": list(j.overrides)})
    try:
        out = aggregate(label=label, results_dir=opts["results_dir"],
                        figures_dir=opts["figures_dir"], docs=opts["docs"] or None,
                        experiments=names,
                        meta={"wall_s": time.perf_counter() - t0, "computed": computed,
                              "cached": len(cached), "command": _command(argv)},
                        expected=expected_runs(plan), force=opts["force"].lower() == "true")
    except (NoRecords, FewerRecords) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print("\n".join(summary_lines(out)))
    print(f"total wall time {(time.perf_counter() - t0) / 60:.1f} min")
    if failures:
        print(f"{len(failures)} sweep(s) failed: {', '.join(n for n, _ in failures)}; "
              "rerun to retry (finished runs are kept)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
