"""uavmec as a BenchMARL task (:mod:`uavmec.benchmarl`; needs the ``benchmarl`` extra, so these
run in their own venv: ``make test-benchmarl``; skipped where BenchMARL is not installed,
where the one test that runs checks that the import names the extra).

* the compatibility layer patches exactly what the installed torchrl lacks, and the values it
  renames reach the loss;
* every ``EnvConfig`` key is a task option of every scenario, and the task's specs are the env's
  (groups from ``env.group_map``, the global state as ``state_spec``);
* one BenchMARL iteration of an on-policy (MAPPO, from Python) and an off-policy (MADDPG,
  through ``python -m uavmec.benchmarl``) algorithm on a smoke scenario, each evaluated on the
  project's episodes by the AoI callback;
* that evaluation equals ``uavmec.evaluate``'s for the same policy (``random``) on the same
  episodes, and the callback's number equals it for the trained policy.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import sys
from pathlib import Path

import pytest

import torch

from uavmec.env.config import ConfigError, EnvConfig
from uavmec.policies import make_heuristic
from uavmec.training.evaluation import evaluate_policy

HAS_BENCHMARL = importlib.util.find_spec("benchmarl") is not None
needs_benchmarl = pytest.mark.skipif(
    not HAS_BENCHMARL, reason="BenchMARL is not installed (the `benchmarl` extra: "
                              "make test-benchmarl)")
if HAS_BENCHMARL:
    import uavmec.benchmarl as ub

SMOKE = {"num_uavs": 2, "num_devices": 4, "noma_users": 1, "episode_slots": 20}
"""A smoke scenario: 2 UAVs, 4 devices, 20-slot episodes."""
EPISODES = 4


def _experiment_config(tmp_path: Path):
    """BenchMARL's base experiment, cut to one 200-frame iteration with an evaluation."""
    from benchmarl.experiment import ExperimentConfig

    ec = ExperimentConfig.get_from_yaml()
    ec.loggers, ec.render, ec.create_json = ["csv"], False, True
    ec.max_n_frames, ec.max_n_iters = None, 1
    for prefix in ("on_policy", "off_policy"):
        setattr(ec, f"{prefix}_collected_frames_per_batch", 200)
        setattr(ec, f"{prefix}_n_envs_per_worker", 2)
    ec.on_policy_minibatch_size, ec.on_policy_n_minibatch_iters = 100, 1
    ec.off_policy_n_optimizer_steps, ec.off_policy_train_batch_size = 2, 32
    ec.evaluation_interval, ec.evaluation_episodes = 200, 2
    ec.save_folder = str(tmp_path)
    return ec


def _tiny_mlp():
    from benchmarl.models.mlp import MlpConfig

    model = MlpConfig.get_from_yaml()
    model.num_cells = [16, 16]
    return model


def test_without_benchmarl_the_import_names_the_extra():
    """In the main venv (no BenchMARL) ``import uavmec.benchmarl`` says what to install."""
    if HAS_BENCHMARL:
        pytest.skip("BenchMARL is installed")
    with pytest.raises(ImportError, match=r'pip install -e "\.\[benchmarl\]"'):
        import uavmec.benchmarl  # noqa: F401


# ------------------------------------------------------------------ compatibility layer
@needs_benchmarl
def test_compat_patches_only_what_torchrl_lacks():
    import torchrl
    import torchrl.collectors as collectors
    from benchmarl.algorithms import ippo, mappo
    from torchrl.objectives import ClipPPOLoss

    before = list(ub.compat.PATCHES)
    assert ub.compat.install() == before  # idempotent: nothing patched twice
    assert collectors.SyncDataCollector is collectors.Collector or \
        "SyncDataCollector" not in " ".join(before)
    new_torchrl = tuple(int(x) for x in torchrl.__version__.split(".")[:2]) >= (0, 11)
    assert (len(before) == 3) is new_torchrl, before
    for module in (mappo, ippo):
        assert issubclass(module.ClipPPOLoss, ClipPPOLoss)
        assert (module.ClipPPOLoss is not ClipPPOLoss) is new_torchrl


# ------------------------------------------------------------------------- the task
@needs_benchmarl
def test_every_env_config_key_is_a_task_option_of_every_scenario():
    assert [m.name.lower() for m in ub.UavmecTask] == list(ub.SCENARIOS)
    keys = {f.name for f in __import__("dataclasses").fields(EnvConfig)}
    for member in ub.UavmecTask:
        task = member.get_task()
        assert set(task.config) == keys | set(ub.ENV_OPTIONS), member
        assert task.env_config().to_dict() == {k: v for k, v in task.config.items()
                                                if k in keys}
    assert ub.UavmecTask.PAPER.get_task().env_config() == EnvConfig()
    assert ub.UavmecTask.OFDMA.get_task().env_config() == EnvConfig(noma_users=1)
    assert ub.UavmecTask.RELAY_ONLY.get_task().env_config() == EnvConfig(uav_compute=False)
    with pytest.raises(ConfigError, match="task.num_device"):
        ub.UavmecTask.PAPER.get_task({"num_device": 9}).env_config()
    with pytest.raises(ConfigError, match="task.noma_users"):
        ub.UavmecTask.PAPER.get_task({"noma_users": 9}).env_config()


@needs_benchmarl
def test_task_specs_are_the_envs_with_the_state_as_state_spec():
    from benchmarl.environments import task_config_registry

    assert task_config_registry["uavmec/ofdma"] is ub.UavmecTask.OFDMA
    task = ub.UavmecTask.PAPER.get_task({**ub.UavmecTask.PAPER.get_task().config, **SMOKE})
    env = task.get_env_fun(num_envs=3, continuous_actions=True, seed=0, device="cpu")()
    cfg = task.env_config()
    assert env.batch_size == (3,) and env.cfg == cfg
    assert task.group_map(env) == env.group_map == {"uav": ["uav_0", "uav_1"], "bs": ["bs_0"]}
    obs = task.observation_spec(env)
    assert set(obs.keys(True, True)) == {("uav", "observation"), ("bs", "observation")}
    assert obs["uav", "observation"].shape == (2, cfg.uav_obs_dim)
    state = task.state_spec(env)
    assert list(state.keys(True, True)) == ["state"] and state["state"].shape == (cfg.state_dim,)
    assert set(task.action_spec(env).keys(True, True)) == {("uav", "action"), ("bs", "action")}
    assert task.info_spec(env) is None and task.action_mask_spec(env) is None
    assert task.supports_continuous_actions() and not task.supports_discrete_actions()
    assert task.max_steps(env) == 20 and not task.has_render(env)


# ------------------------------------------------- evaluation on the project's episodes
@needs_benchmarl
def test_random_on_the_project_episodes_equals_uavmec_evaluate(tmp_path):
    """The same policy on the same episodes: the task's evaluation and ``uavmec.evaluate``."""
    from hydra.core.global_hydra import GlobalHydra

    from uavmec.apps import evaluate as app
    from uavmec.cli import run_app

    seed = 3
    cfg = EnvConfig.from_dict(SMOKE)
    eval_seed = seed + ub.EVAL_SEED_OFFSET
    ours = ub.evaluate_on_project_episodes(make_heuristic("random", cfg, seed=eval_seed), cfg,
                                           seed=seed, episodes=EPISODES)
    assert ours["eval_seed"] == eval_seed and ours["episodes"] == EPISODES
    baselines = ub.heuristic_baselines(cfg, seed=seed, episodes=EPISODES)
    args = ["policy=random", f"seed={seed}", f"eval.episodes={EPISODES}",
            f"out_dir={tmp_path / 'ev'}", *(f"env.{k}={v}" for k, v in SMOKE.items())]
    out = io.StringIO()
    GlobalHydra.instance().clear()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out):
        mp.setattr(sys, "argv", ["uavmec.evaluate", *args])
        run_app(app.main, "evaluate")
    printed = json.loads(out.getvalue().strip().splitlines()[-1])
    assert printed["eval_seed"] == eval_seed and printed["episodes"] == EPISODES
    assert ours["aoi_bs"] == printed["aoi_bs"] == baselines["random"]
    assert ours["aoi_uav"] == printed["aoi_uav"]


# ----------------------------------------------------------- one BenchMARL iteration
@needs_benchmarl
def test_one_mappo_iteration_from_python_logs_aoi_on_the_project_episodes(tmp_path):
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment

    torch.manual_seed(0)
    task = ub.UavmecTask.PAPER.get_task()
    task.config.update(SMOKE)
    callback = ub.AoIEvaluation(episodes=EPISODES)
    algo = MappoConfig.get_from_yaml()
    exp = Experiment(task=task, algorithm_config=algo, model_config=_tiny_mlp(), seed=1,
                     config=_experiment_config(tmp_path), callbacks=[callback])
    assert exp.state_spec is not None  # the centralised critic reads the global state
    critic_in = exp.losses["uav"].critic_network.in_keys
    assert "state" in critic_in, critic_in
    loss = exp.losses["uav"]  # compat renamed critic_coef/entropy_coef: the values arrived
    assert float(loss.critic_coeff) == algo.critic_coef
    assert float(loss.entropy_coeff) == algo.entropy_coef
    exp.run()
    assert exp.total_frames == 200 and exp.n_iters_performed == 1
    assert len(callback.history) == 1 and callback.history[0]["total_frames"] == 200
    direct = evaluate_policy(exp.policy, task.env_config(), episodes=EPISODES,
                             seed=1 + ub.EVAL_SEED_OFFSET)
    assert callback.history[0]["aoi_bs"] == direct["aoi_bs"]
    assert callback.history[0]["aoi_uav"] == direct["aoi_uav"]
    assert ub.read_history(exp.folder_name) == callback.history
    scalars = Path(exp.folder_name) / exp.name / "scalars"
    for name in ("eval_uavmec_aoi_bs", "eval_uavmec_aoi_uav", "collection_info_aoi_bs"):
        assert (scalars / f"{name}.csv").is_file(), sorted(p.name for p in scalars.iterdir())


def _run_cli(args: list[str], cwd: Path) -> tuple[int, str, str]:
    """``python -m uavmec.benchmarl args`` in this process, in ``cwd``."""
    from hydra.core.global_hydra import GlobalHydra

    from uavmec.benchmarl import __main__ as cli

    out, err, code = io.StringIO(), io.StringIO(), 0
    GlobalHydra.instance().clear()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        mp.chdir(cwd)
        mp.setattr(sys, "argv", ["uavmec.benchmarl", *args])
        try:
            cli.run()
        except SystemExit as exc:
            code = int(exc.code or 0)
    return code, out.getvalue(), err.getvalue()


CLI_SMOKE = [*(f"task.{k}={v}" for k, v in SMOKE.items()), "experiment.max_n_frames=null",
             "experiment.max_n_iters=1", "experiment.off_policy_collected_frames_per_batch=200",
             "experiment.off_policy_n_envs_per_worker=2", "experiment.off_policy_n_optimizer_steps=2",
             "experiment.off_policy_train_batch_size=32", "experiment.evaluation_interval=200",
             "experiment.evaluation_episodes=2", f"eval.episodes={EPISODES}",
             "model.num_cells=[16,16]", "critic_model.num_cells=[16,16]"]


@needs_benchmarl
def test_one_maddpg_iteration_through_the_command(tmp_path):
    code, out, err = _run_cli(["algorithm=maddpg", "task=uavmec/ofdma", "seed=2", *CLI_SMOKE],
                              tmp_path)
    assert code == 0, err[-3000:]
    last = json.loads(out.strip().splitlines()[-1])
    assert last["algorithm"] == "maddpg" and last["task"] == "uavmec/ofdma"
    assert last["frames"] == 200 and last["iterations"] == 1
    assert last["eval_seed"] == 2 + ub.EVAL_SEED_OFFSET and last["episodes"] == EPISODES
    cfg = EnvConfig.from_dict(SMOKE, noma_users=1)
    assert last["baselines_aoi_bs"] == ub.heuristic_baselines(cfg, seed=2, episodes=EPISODES)
    runs = list((tmp_path / "outputs" / "benchmarl").glob("maddpg-seed2-*"))
    assert len(runs) == 1
    metrics = json.loads((runs[0] / "metrics.json").read_text())
    assert metrics["env"] == cfg.to_dict() and metrics["aoi_bs"] == last["aoi_bs"]
    # trained for one iteration, evaluated after it: the callback's number is the final one
    assert [e["aoi_bs"] for e in metrics["evaluations"]] == [last["aoi_bs"]]
    assert 0.0 < last["aoi_bs"] < 20.0 + 1  # at most the episode length (plus the first slot)


@needs_benchmarl
@pytest.mark.parametrize(("args", "needle"), [
    (["algorithm=qmix"], "`algorithm`"),
    (["algorithm=mappo", "task.num_devices=0"], "`task.num_devices`"),
    (["algorithm=mappo", "task.num_device=9"], "`task.num_devices`"),
    (["algorithm=mappo", "eval.episodes=0"], "`eval.episodes`"),
    (["algorithm=mappo", "eval.baselines=[nobody]"], "`eval.baselines`"),
])
def test_the_command_refuses_bad_values_naming_the_key(tmp_path, args, needle):
    code, _, err = _run_cli(args, tmp_path)
    assert code == 2 and needle in err, err[-2000:]
    assert not (tmp_path / "outputs" / "benchmarl").exists() or not any(
        (tmp_path / "outputs" / "benchmarl").rglob("*.csv"))


def _baseline_job(tmp_path: Path, *overrides: str):
    from hydra import compose

    from uavmec.sweeps import runs as R

    with R.compose_context():
        return compose("sweep", overrides=[
            "algo=bm_mappo", "profile=smoke", "profile.iterations=2", "profile.eval_episodes=3",
            *(f"env.{k}={v}" for k, v in SMOKE.items()), f"results_dir={tmp_path}",
            "experiment_name=fig12_benchmarl_baselines", *overrides])


@needs_benchmarl
def test_a_baseline_sweep_job_trains_evaluates_and_records_reproducibly(tmp_path):
    """``algo=bm_mappo`` as a sweep job: a record on the project's evaluation episodes (the
    same seeds as every run of that seed), stating what ran, indexed for its experiment; the
    same job in another results folder gives the same numbers (BenchMARL seeded on CPU), and
    a second call finds it cached."""
    from uavmec.sweeps import runs as R

    cfg = _baseline_job(tmp_path / "a")
    out = R.run_job(cfg)
    assert out["status"] == "ran"
    spec = R.spec_from_cfg(cfg)
    rec = R.ResultStore(tmp_path / "a").load(spec.key)
    assert rec.algo == "bm_mappo" and rec.policy == "bm_mappo" and rec.eval_episodes == 3
    assert rec.extra["options"] == spec.algo_config and rec.extra["options"]["frames"] == 400
    assert rec.extra["frames"] == 6000 and rec.extra["iterations"] == 1  # one whole batch
    assert rec.extra["eval_seed"] == spec.seed + 1_000_003
    assert rec.extra["framework_config"]["benchmarl"] == "1.5.1"
    assert rec.extra["framework_config"]["model"]["num_cells"] == [128, 128]
    assert rec.extra["provenance"]["torch"].startswith("2.")
    assert len(rec.per_device_aoi_bs) == SMOKE["num_devices"]
    assert all(a <= b + 1e-6 for a, b in zip(rec.per_device_aoi_uav, rec.per_device_aoi_bs))
    assert 0.0 < rec.aoi_bs < SMOKE["episode_slots"] + 1
    assert R.ResultStore(tmp_path / "a").index_keys(spec.profile_name,
                                                    "fig12_benchmarl_baselines") == [spec.key]
    assert R.run_job(cfg)["status"] == "cached"
    again = R.run_job(_baseline_job(tmp_path / "b"))
    rec_b = R.ResultStore(tmp_path / "b").load(spec.key)
    assert again["key"] == spec.key and rec_b.aoi_bs == rec.aoi_bs
    assert rec_b.per_device_aoi_bs == rec.per_device_aoi_bs
