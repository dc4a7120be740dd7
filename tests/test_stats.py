"""Statistics over seeds (Student-t CI and paired tests from scipy) and the result-record schema."""

from __future__ import annotations

import json
import math

import pytest

from uavmec.analysis.results import (RunRecord, aggregate_curves, env_diff, filter_records,
                                     load_records, make_record, paired_improvement,
                                     reward_curves, save_record, trend)
from uavmec.analysis.stats import (VERDICTS, compare, group_by, mean_ci, normal_ppf,
                                   student_t_cdf, student_t_ppf, verdict)
from uavmec.env.config import EnvConfig

# two-sided 95 % t quantiles from printed tables (independent of scipy)
T975 = {1: 12.7062, 2: 4.3027, 3: 3.1824, 4: 2.7764, 5: 2.5706, 10: 2.2281, 20: 2.0860,
        30: 2.0423, 60: 2.0003, 120: 1.9799}


@pytest.mark.parametrize("df,t", sorted(T975.items()))
def test_t_quantile_table(df, t):
    assert abs(student_t_ppf(0.975, df) - t) < 1e-3
    assert abs(student_t_cdf(t, df) - 0.975) < 1e-4


def test_t_quantiles_to_six_digits():
    # t_{0.975,2} = √(2/(α(2−α))) − … ; closed form for df = 2: t = (2p−1)·√(2/(4p(1−p)))
    p = 0.975
    assert student_t_ppf(p, 2) == pytest.approx((2 * p - 1) * math.sqrt(2 / (4 * p * (1 - p))),
                                               abs=1e-9)
    assert student_t_ppf(0.975, 2) == pytest.approx(4.302653, abs=1e-6)
    assert student_t_ppf(0.975, 4) == pytest.approx(2.776445, abs=1e-6)
    assert student_t_ppf(0.975, math.inf) == pytest.approx(1.959964, abs=1e-6)
    with pytest.raises(ValueError):
        student_t_ppf(0.975, 0)


def test_other_quantiles():
    assert abs(student_t_ppf(0.995, 1) - 63.657) < 1e-3
    assert abs(student_t_ppf(0.995, 2) - 9.925) < 1e-3
    assert abs(student_t_ppf(0.95, 4) - 2.132) < 1e-3
    assert student_t_ppf(0.025, 3) == pytest.approx(-student_t_ppf(0.975, 3), abs=1e-12)
    assert student_t_ppf(0.5, 7) == 0.0
    assert abs(normal_ppf(0.975) - 1.959964) < 1e-6
    assert abs(student_t_ppf(0.975, 1e6) - 1.959964) < 1e-4
    assert abs(student_t_cdf(0.0, 3) - 0.5) < 1e-12
    # df = 1 is Cauchy: F(t) = ½ + atan(t)/π
    for t in (-3.0, -0.5, 0.7, 10.0):
        assert abs(student_t_cdf(t, 1) - (0.5 + math.atan(t) / math.pi)) < 1e-10
    with pytest.raises(ValueError):
        student_t_ppf(1.0, 3)


def test_mean_ci_by_hand():
    ci = mean_ci([1, 2, 3])
    assert ci.mean == 2.0 and ci.std == 1.0 and ci.n == 3
    assert abs(ci.half_width - 4.3027 / math.sqrt(3)) < 1e-3
    assert abs(ci.half_width - 2.484) < 1e-3
    assert abs(mean_ci([1, 2, 3], confidence=0.99).half_width - 9.925 / math.sqrt(3)) < 1e-3
    ci2 = mean_ci([6.0, 8.0])  # s = √2, t = 12.706: half-width = 12.706
    assert abs(ci2.half_width - 12.706) < 1e-3
    assert ci2.low == pytest.approx(7 - 12.7062, abs=1e-3)
    assert mean_ci([5.0, 5.0, 5.0]).half_width == 0.0


def test_single_value_has_no_half_width():
    ci = mean_ci([4.0])
    assert ci.mean == 4.0 and ci.n == 1 and math.isnan(ci.half_width) and math.isnan(ci.std)
    with pytest.raises(ValueError):
        mean_ci([])


def test_group_by_dicts():
    rows = [{"a": "x", "env": {"k": 1}, "v": 1.0}, {"a": "x", "env": {"k": 1}, "v": 3.0},
            {"a": "x", "env": {"k": 2}, "v": 10.0}, {"a": "y", "env": {"k": 1}, "v": 4.0},
            {"a": "y", "env": {"k": 1}, "v": None}]
    groups = group_by(rows, by=("a", "env.k"), value="v")
    assert [g.key for g in groups] == [("x", 1), ("x", 2), ("y", 1)]
    assert groups[0].values == (1.0, 3.0) and groups[0].ci.mean == 2.0
    assert abs(groups[0].ci.half_width - 12.7062 * math.sqrt(2) / math.sqrt(2)) < 1e-3
    assert groups[2].ci.n == 1  # the None value is skipped


# ------------------------------------------------------------------ comparisons
def test_paired_compare_by_hand():
    # per-seed 1 − a/b = 0.4, 0.2, 0.3: mean 0.3, s = 0.1, t_{0.975,2} = 4.302653
    e = compare([6.0, 8.0, 7.0], [10.0, 10.0, 10.0], paired=True)
    half = 4.302653 * 0.1 / math.sqrt(3)
    assert e.paired and e.n == 3 and e.effect == pytest.approx(0.3)
    assert (e.low, e.high) == (pytest.approx(0.3 - half, abs=1e-6), pytest.approx(0.3 + half, abs=1e-6))
    # paired t on the per-seed differences: t = 0.3/(0.1/√3) = 5.196, df 2 → p = 0.0351
    assert e.p == pytest.approx(0.035099, abs=1e-5)
    assert e.mean_a == 7.0 and e.mean_b == 10.0
    assert verdict(e, expected_sign=1) == "agrees" and verdict(e, expected_sign=-1) == "disagrees"
    # a noisy pair straddles 0
    wide = compare([9.0, 11.0], [10.0, 10.0], paired=True)
    assert wide.low < 0 < wide.high and verdict(wide, expected_sign=1) == "inconclusive"
    # one seed: an effect, no interval, no verdict
    one = compare([6.0], [10.0], paired=True)
    assert one.effect == pytest.approx(0.4) and not one.has_ci and math.isnan(one.p)
    assert verdict(one, expected_sign=1) == "needs ≥ 2 seeds" == VERDICTS[3]
    assert verdict(None, expected_sign=1) == VERDICTS[3]
    # equal per-seed ratios: no spread, p from the sign alone (scipy would give NaN)
    same = compare([6.0, 7.0], [12.0, 14.0], paired=True)
    assert same.p == 0.0 and same.low == same.high == pytest.approx(0.5)
    assert compare([6.0, 7.0], [6.0, 7.0], paired=True).p == 1.0
    # p < 0.05 exactly when the 95 % interval excludes 0 (same statistic)
    for a, b in (([6.0, 8.0, 7.0], [10.0, 10.0, 10.0]), ([9.0, 11.0, 10.5], [10.0, 10.0, 10.0]),
                 ([5.0, 6.0], [5.5, 7.5])):
        e = compare(a, b, paired=True)
        assert (e.p < 0.05) == (e.low > 0 or e.high < 0)
    with pytest.raises(ValueError):
        compare([1.0, 2.0], [1.0], paired=True)


def test_unpaired_compare_by_hand():
    # a = 6, 8 and b = 10, 12 (each variance 2): se² = 2/2 + 2/2 = 2, Welch df = 2² / (1 + 1) = 2
    e = compare([6.0, 8.0], [10.0, 12.0], paired=False)
    half = 4.302653 * math.sqrt(2.0) / 11
    assert not e.paired and e.n == 2 and e.effect == pytest.approx(1 - 7 / 11)
    assert e.low == pytest.approx(1 - 7 / 11 - half, abs=1e-6)
    assert e.high == pytest.approx(1 - 7 / 11 + half, abs=1e-6)
    # Welch t = −4/√2 = −2.828, df 2: p = 0.1056 (two-sided)
    assert e.p == pytest.approx(0.10557, abs=1e-4)
    assert verdict(e, expected_sign=1) == "inconclusive"  # 4.30·√2/11 = 0.553 > 0.364
    far = compare([6.0, 6.5, 7.0], [12.0, 12.5, 13.0], paired=False)
    assert verdict(far, expected_sign=1) == "agrees" and verdict(far, expected_sign=-1) == "disagrees"
    assert not compare([6.0], [9.0, 11.0], paired=False).has_ci


# ------------------------------------------------------------------ result records
def rec(algo, seed, aoi_bs, aoi_uav=1.0, **env):
    return make_record(algo=algo, seed=seed, cfg=EnvConfig.from_dict(env), aoi_uav=aoi_uav,
                       aoi_bs=aoi_bs)


def test_record_round_trip_and_defaults(tmp_path):
    cfg = EnvConfig.from_dict(num_devices=9, noma_users=1)
    r = make_record(algo="frl", seed=3, cfg=cfg, aoi_uav=2.5, aoi_bs=6.0,
                    train_rewards={"uav": [-1.0, -0.5], "bs": [-2.0, -1.0]}, wall_s=1.5)
    assert r.env == {"num_devices": 9, "noma_users": 1} == env_diff(cfg)
    assert r.get("env.num_devices") == 9 and r.get("env.hop1_subcarriers") == 4
    assert r["env.uav_compute"] is True and r.get("train_rewards.bs") == [-2.0, -1.0]
    assert r.lower_bound_bs is not None and r.lower_bound_bs > 0
    save_record(r, tmp_path / "a" / "r.json")
    (tmp_path / "b.json").write_text(json.dumps([rec("greedy", 0, 9.0).to_dict()]))
    loaded = load_records(tmp_path)
    assert [x.algo for x in loaded] == ["frl", "greedy"]
    assert loaded[0].to_dict() == r.to_dict()


def test_record_validation_names_the_key():
    good = rec("frl", 0, 5.0).to_dict()
    for key, value, word in (("algo", "ppo", "algo"), ("seed", 1.5, "seed"),
                             ("env", {"num_devices": 0}, "num_devices"),
                             ("aoi_bs", "x", "aoi_bs"), ("per_device_aoi_bs", [1.0], "per_device")):
        with pytest.raises(ValueError, match=word):
            RunRecord.from_dict({**good, key: value})
    with pytest.raises(ValueError, match="typo"):
        RunRecord.from_dict({**good, "typo": 1})
    # every registered policy is a valid algo: the built-in heuristics, greedy_obs among them
    from uavmec import registry
    from uavmec.policies import heuristics  # noqa: F401 (registers them)

    for name in registry.policy_names():
        assert RunRecord.from_dict({**good, "algo": name}).algo == name


def test_filter_and_curves_by_hand():
    recs = [rec("frl", 0, 6.0, num_devices=9), rec("frl", 1, 8.0, num_devices=9),
            rec("frl", 0, 10.0, num_devices=18), rec("maddpg", 0, 12.0, num_devices=9),
            rec("frl", 0, 3.0, num_devices=9, hop1_subcarriers=2)]
    assert len(filter_records(recs, {"env.num_devices": 9})) == 4
    assert len(filter_records(recs, {"env.hop1_subcarriers": {2, 3}}, algo="frl")) == 1
    assert len(filter_records(recs, {"aoi_bs": lambda v: v > 7})) == 3
    curves = aggregate_curves(recs, x="env.num_devices", y="aoi_bs",
                              curve=("algo", "env.hop1_subcarriers"))
    assert set(curves) == {("frl", 2), ("frl", 4), ("maddpg", 4)}
    c = curves[("frl", 4)]
    assert c.x == (9.0, 18.0) and c.mean == (7.0, 10.0) and c.n == (2, 1)
    assert abs(c.half_width[0] - 12.7062) < 1e-3 and math.isnan(c.half_width[1])


def test_reward_curves_uneven_lengths():
    a = make_record(algo="frl", seed=0, cfg=EnvConfig(), aoi_uav=1, aoi_bs=2,
                    train_rewards={"uav": [1.0, 2.0, 3.0], "bs": [0.0, 0.0, 0.0]})
    b = make_record(algo="frl", seed=1, cfg=EnvConfig(), aoi_uav=1, aoi_bs=2,
                    train_rewards={"uav": [3.0, 4.0], "bs": [0.0, 0.0]})
    c = reward_curves([a, b], group="uav")[("frl",)]
    assert c.x == (0.0, 1.0, 2.0) and c.mean == (2.0, 3.0, 3.0) and c.n == (2, 2, 1)


def test_paired_improvement_and_trend_by_hand():
    recs = [rec("frl", 0, 6.0), rec("frl", 1, 8.0), rec("maddpg", 0, 10.0), rec("maddpg", 1, 12.0),
            rec("frl", 0, 4.0, num_devices=9), rec("maddpg", 0, 6.0, num_devices=9),
            rec("maddpg", 0, 100.0, num_devices=30)]  # unmatched: ignored
    p = paired_improvement(recs, key="algo", a="frl", b="maddpg")
    # groups: K = 15 (7 vs 11), K = 9 (4 vs 6): means 5.5 vs 8.5
    assert p.n_groups == 2 and p.mean_a == 5.5 and p.mean_b == 8.5
    assert math.isclose(p.improvement, 1 - 5.5 / 8.5)
    top = paired_improvement(recs, key="algo", a="frl", b="maddpg", at_max="env.num_devices")
    assert top.n_groups == 1 and math.isclose(top.improvement, 1 - 7 / 11)
    assert paired_improvement(recs, key="algo", a="frl", b="greedy") is None
    t = trend(recs, x="env.num_devices")
    assert (t.up, t.down, t.n) == (2, 0, 2)  # frl 4 → 7, maddpg 6 → 100
