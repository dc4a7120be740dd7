"""Training diagnostics (action saturation, critic quality) and the learning-curve plot."""

from __future__ import annotations

import json
import math

import pytest
import torch

import uavmec
from uavmec.env.config import EnvConfig
from uavmec.training.evaluation import evaluate_policy
from uavmec.plotting import learning_curves as LC
from uavmec.training import diagnostics as D
from uavmec.training.learner import make_learner

TINY = {"num_devices": 4, "num_uavs": 2, "hop2_subcarriers": 2}
NET = {"actor_hidden": [8], "local_critic_hidden": [8], "global_critic_hidden": [8]}


# ----------------------------------------------------------------------------- actions
def test_action_dim_names_follow_the_layouts():
    cfg = EnvConfig(num_devices=3, num_uavs=2, hop2_subcarriers=2)
    names = D.action_dim_names(cfg)
    assert names["uav"] == ["move_x", "move_y", "score_1", "score_2", "score_3", "power",
                            "weight_1", "weight_2", "cpu"]
    assert names["bs"] == ["sub_1_1", "sub_1_2", "sub_2_1", "sub_2_2", "cpu_1", "cpu_2"]
    assert len(names["uav"]) == cfg.uav_action_dim and len(names["bs"]) == cfg.bs_action_dim


def test_action_stats_on_a_hand_made_tensor():
    cfg = EnvConfig(num_devices=2, num_uavs=2, hop2_subcarriers=1)
    # UAV layout [move_x, move_y, score_1, score_2, power, weight_1, cpu] (A_U = 7)
    uav = torch.tensor([[[1.0, -0.5, 0.995, 0.0, 0.2, -1.0, 0.0],
                         [-1.0, 0.5, 0.5, -0.999, 0.4, 0.0, 0.0]]])         # [1, M=2, 7]
    uav = torch.stack([uav, uav])                                          # [2, 1, 2, 7]
    # BS layout [sub_1_1, sub_2_1, cpu_1, cpu_2] (A_B = 4)
    bs = torch.tensor([[[1.0, 0.0, -0.2, 0.6]]]).expand(2, 1, 1, 4)
    s = D.action_stats(uav, bs, cfg, threshold=0.99)
    approx = pytest.approx
    assert s["action/uav/move_x/mean"] == approx(0.0)
    assert s["action/uav/move_x/saturated"] == approx(1.0)
    assert s["action/uav/move_y/mean"] == approx(0.0)
    assert s["action/uav/move_y/saturated"] == approx(0.0)
    assert s["action/uav/score/mean"] == approx((0.995 + 0.0 + 0.5 - 0.999) / 4)
    assert s["action/uav/score/saturated"] == approx(0.5)
    assert s["action/uav/power/mean"] == approx(0.3)
    assert s["action/uav/weight/mean"] == approx(-0.5)
    assert s["action/uav/weight/saturated"] == approx(0.5)
    assert s["action/uav/cpu/saturated"] == approx(0.0)
    assert s["action/uav/saturated"] == approx(5 / 14)
    assert s["action/bs/bs_sub/mean"] == approx(0.5)
    assert s["action/bs/bs_sub/saturated"] == approx(0.5)
    assert s["action/bs/bs_cpu/mean"] == approx(0.2)
    assert s["action/bs/bs_cpu/saturated"] == approx(0.0)
    assert s["action/bs/saturated"] == approx(0.25)
    assert all(isinstance(v, float) for v in s.values())
    # a lower threshold counts 0.6 too
    assert D.action_stats(uav, bs, cfg, threshold=0.5)["action/bs/bs_cpu/saturated"] \
        == approx(0.5)


def test_action_stats_refuses_a_wrong_layout():
    cfg = EnvConfig(**TINY)
    with pytest.raises(ValueError, match="uav action"):
        D.action_stats(torch.zeros(3, 2, cfg.uav_action_dim + 1),
                       torch.zeros(3, 1, cfg.bs_action_dim), cfg)


# ----------------------------------------------------------------------------- returns
def test_discounted_returns_hand_worked():
    r = torch.tensor([1.0, 2.0, 4.0]).reshape(1, 3, 1)
    g = D.discounted_returns(r, 0.5)
    # G_2 = 4, G_1 = 2 + 0.5·4 = 4, G_0 = 1 + 0.5·4 = 3
    assert g.shape == r.shape
    assert g.flatten().tolist() == pytest.approx([3.0, 4.0, 4.0])


def test_discounted_returns_match_a_double_loop():
    gen = torch.Generator().manual_seed(0)
    r = torch.randn(3, 7, 2, 1, generator=gen)
    gamma = 0.9
    g = D.discounted_returns(r, gamma)
    ref = torch.zeros_like(r)
    for e in range(3):
        for t in range(7):
            for j in range(t, 7):
                ref[e, t] += gamma ** (j - t) * r[e, j]
    torch.testing.assert_close(g, ref)


def test_discounted_returns_stop_at_done():
    r = torch.ones(1, 4, 1)
    done = torch.tensor([False, True, False, False]).reshape(1, 4, 1)
    g = D.discounted_returns(r, 0.5, done=done)
    assert g.flatten().tolist() == pytest.approx([1.5, 1.0, 1.5, 1.0])


def test_valid_mask():
    m = D.valid_mask(100, 0.9)          # H = min(50, 30) = 30
    assert m.shape == (100,) and m.dtype == torch.bool
    assert int(m.sum()) == 70 and bool(m[69]) and not bool(m[70])
    assert int(D.valid_mask(100, 0.99).sum()) == 50   # H capped at T // 2
    assert int(D.valid_mask(10, 1.0).sum()) == 5


def test_critic_quality_shift_and_mask():
    gen = torch.Generator().manual_seed(1)
    g = torch.randn(2, 6, 3, 1, generator=gen)
    out = D.critic_quality(g + 1.5, g)
    assert out["corr"] == pytest.approx(1.0, abs=1e-5)
    assert out["bias"] == pytest.approx(1.5, abs=1e-5)
    assert out["rmse"] == pytest.approx(1.5, abs=1e-5)
    # the last 2 slots are garbage; the [T] time mask drops them
    q = g + 1.5
    q[:, 4:] = -100.0
    bad = D.critic_quality(q, g)
    assert bad["bias"] < 0
    mask = torch.arange(6) < 4
    good = D.critic_quality(q, g, valid=mask)
    assert good["corr"] == pytest.approx(1.0, abs=1e-5)
    assert good["bias"] == pytest.approx(1.5, abs=1e-5)
    # a full-shape mask gives the same
    full = mask.reshape(1, 6, 1, 1).expand_as(g)
    assert D.critic_quality(q, g, valid=full) == pytest.approx(good)


def test_critic_quality_anticorrelated_and_empty():
    g = torch.arange(10.0)
    assert D.critic_quality(-g, g)["corr"] == pytest.approx(-1.0, abs=1e-6)
    empty = D.critic_quality(g, g, valid=torch.zeros(10, dtype=torch.bool))
    assert all(math.isnan(v) for v in empty.values())


# ----------------------------------------------------------------------------- on a rollout
@pytest.fixture(scope="module")
def tiny_env():
    return uavmec.make_env(batch_size=(2,), seed=0, **TINY)


@pytest.mark.parametrize("algo,hyper", [("frl", {}), ("maddpg", {}),
                                        ("frl", {"use_local_critics": False})])
def test_rollout_diagnostics_on_a_tiny_env(tiny_env, algo, hyper):
    cfg = tiny_env.cfg
    learner = make_learner(algo, cfg, net=NET, seed=0, **hyper)
    td = tiny_env.rollout(10, learner.policy, break_when_any_done=False)
    q = D.q_on_rollout(learner.loss, td)
    m = cfg.num_uavs
    assert q["bs"].shape == (2, 10, 1, 1)
    has_uav = hyper.get("use_local_critics", True)
    assert ("uav" in q) == has_uav
    if has_uav:
        assert q["uav"].shape == (2, 10, m, 1)
    assert all(not v.requires_grad for v in q.values())
    out = D.rollout_diagnostics(learner.loss, td, cfg, 0.99)
    expected = {f"critic/bs/{k}" for k in ("corr", "bias", "rmse")}
    if has_uav:
        expected |= {f"critic/uav/{k}" for k in ("corr", "bias", "rmse")}
    assert expected <= set(out)
    assert not any(k.startswith("critic/uav") for k in out) or has_uav
    assert {"action/uav/saturated", "action/bs/saturated", "action/uav/move_x/mean",
            "action/bs/bs_sub/saturated"} <= set(out)
    assert all(isinstance(v, float) and math.isfinite(v) for v in out.values()), out


@pytest.mark.parametrize("algo,hyper,keys", [
    ("maddpg", {}, {"uav": "pred_value_uav", "bs": "pred_value_bs"}),
    ("frl", {"twin_global": False}, {"bs": "pred_value_global"}),
])
def test_q_on_rollout_matches_the_loss_predictions(tiny_env, algo, hyper, keys):
    """The Q of the executed actions is what the critic loss itself predicts on that batch."""
    learner = make_learner(algo, tiny_env.cfg, net=NET, seed=1, **hyper)
    td = tiny_env.rollout(6, learner.policy, break_when_any_done=False)
    q = D.q_on_rollout(learner.loss, td)
    with torch.no_grad():
        logs = learner.loss.critic_loss(td.reshape(-1))
    for group, key in keys.items():
        assert q[group].mean().item() == pytest.approx(logs[key].item(), rel=1e-5, abs=1e-6)


def test_evaluate_policy_return_rollout():
    cfg = EnvConfig(**TINY, episode_slots=5)
    learner = make_learner("frl", cfg, net=NET, seed=0)
    plain = evaluate_policy(learner.policy, cfg, episodes=2, seed=3)
    res = evaluate_policy(learner.policy, cfg, episodes=2, seed=3, return_rollout=True)
    td = res.pop("rollout")
    assert "rollout" not in plain and res == plain
    assert td.batch_size == (2, 5)
    out = D.rollout_diagnostics(learner.loss, td, cfg)
    assert math.isfinite(out["critic/bs/rmse"])


# ----------------------------------------------------------------------------- plotting
def _metrics(**extra):
    hist = [{"iteration": i, "frames": 100 * i, "aoi_bs": 20.0 - i, "aoi_uav": 5.0,
             "wall_s": 1.5 * i, "updates": 10 * i} for i in range(6)]
    return {"algo": "frl", "seed": 0, "history": {"eval": hist}, "random_aoi_bs": 22.0,
            "greedy_aoi_bs": 12.0, "bound_aoi_bs": 6.0, **extra}


@pytest.mark.parametrize("x", ["wall_s", "updates"])
def test_plot_learning_curve_writes_a_png(tmp_path, x):
    paths = LC.plot_learning_curve(_metrics(), tmp_path / "curve.png", x=x)
    assert paths == [tmp_path / "curve.png"]
    data = paths[0].read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_plot_learning_curve_pdf_and_train_py_names(tmp_path):
    # train.py writes eval_history, baselines{...} and lower_bound_bs
    metrics = _metrics()
    hist = metrics.pop("history")["eval"]
    for k in ("random_aoi_bs", "greedy_aoi_bs", "bound_aoi_bs"):
        metrics.pop(k)
    metrics.update(eval_history=hist, lower_bound_bs=6.0,
                   baselines={"random": {"aoi_bs": 22.0, "aoi_uav": 9.0},
                              "greedy": {"aoi_bs": 12.0, "aoi_uav": 4.0}})
    assert LC.baseline_values(metrics) == {"random": 22.0, "greedy": 12.0, "bound": 6.0}
    paths = LC.plot_learning_curve(metrics, tmp_path / "sub" / "curve.pdf")
    assert [p.name for p in paths] == ["curve.png", "curve.pdf"]
    assert paths[1].read_bytes()[:4] == b"%PDF"


def test_plot_learning_curve_falls_back_to_frames_and_refuses_empty(tmp_path):
    metrics = _metrics()
    for r in metrics["history"]["eval"]:
        del r["wall_s"]
    with pytest.warns(UserWarning, match="frames"):
        LC.plot_learning_curve(metrics, tmp_path / "a.png")
    with pytest.raises(ValueError, match="evaluation history"):
        LC.plot_learning_curve({"history": {"eval": []}}, tmp_path / "b.png")
    with pytest.raises(ValueError, match="x must be"):
        LC.plot_learning_curve(_metrics(), tmp_path / "c.png", x="seconds")


def test_cli(tmp_path, capsys):
    assert LC.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "metrics.json" in err and err.count("\n") == 1
    (tmp_path / "metrics.json").write_text(json.dumps({"algo": "frl", "eval_history": []}))
    assert LC.main([str(tmp_path)]) == 2
    assert "evaluation history" in capsys.readouterr().err
    (tmp_path / "metrics.json").write_text(json.dumps(_metrics()))
    assert LC.main([str(tmp_path), "--x", "updates"]) == 0
    assert (tmp_path / "learning_curve.png").stat().st_size > 1000


def test_rollout_diagnostics_use_centred_returns(tiny_env):
    """With reward centring the critics fit returns of r − r̄; the diagnostics compare to those."""
    cfg = tiny_env.cfg
    learner = make_learner("maddpg", cfg, net=NET, seed=2)
    loss = learner.loss
    if not hasattr(loss, "reward_mean_bs"):
        pytest.skip("this loss has no reward centring")
    td = tiny_env.rollout(10, learner.policy, break_when_any_done=False)
    plain = D.rollout_diagnostics(loss, td, cfg, 0.9)
    assert D.reward_offset(loss, "bs") == 0.0
    loss.reward_centering = True
    assert D.reward_offset(loss, "bs") == 0.0          # r̄ unset (NaN) -> no shift
    loss.reward_mean_bs.fill_(-3.0)
    assert D.reward_offset(loss, "bs") == -3.0
    centred = D.rollout_diagnostics(loss, td, cfg, 0.9)
    q = D.q_on_rollout(loss, td)["bs"]
    g = D.discounted_returns(td["next", "bs", "reward"] + 3.0, 0.9)
    ref = D.critic_quality(q, g, valid=D.valid_mask(10, 0.9))
    assert centred["critic/bs/bias"] == pytest.approx(ref["bias"], rel=1e-5)
    assert centred["critic/bs/bias"] != pytest.approx(plain["critic/bs/bias"])
    assert centred["critic/uav/bias"] == pytest.approx(plain["critic/uav/bias"])
