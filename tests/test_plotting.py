"""Figures and tables of SPEC §13 from a small synthetic record set."""

from __future__ import annotations

import math
import warnings

import pytest

from uavmec.analysis.results import RunRecord, headline_claims, make_record
from uavmec.env.config import EnvConfig
from uavmec.plotting import figures as F


RECORD_KEYS = ("train_rewards", "trajectory", "eval_rewards", "tag")


def rec(algo, seed, aoi_bs, aoi_uav, **kw):
    env = {k: v for k, v in kw.items() if k not in RECORD_KEYS}
    extra = {k: v for k, v in kw.items() if k in RECORD_KEYS}
    return make_record(algo=algo, seed=seed, cfg=EnvConfig.from_dict(env), aoi_uav=aoi_uav,
                       aoi_bs=aoi_bs, **extra)


def trajectory(k: int, m: int = 5, steps: int = 6) -> dict:
    devices = [[20.0 + 15 * i, 30.0 + 10 * (i % 4)] for i in range(k)]
    uav = [[[40.0 * j + 20 + 2 * t, 100.0 + t] for j in range(m)] for t in range(steps)]
    return {"uav_xy": uav, "devices": devices, "bs": [100.0, 100.0], "coverage_radius_m": 60.0}


@pytest.fixture(scope="module")
def sweep() -> list[RunRecord]:
    """Every figure's sweep at two seeds, AoI = simple functions of the setting."""
    out = []
    for seed in (0, 1):
        for algo, base in (("frl", 5.0), ("maddpg", 7.0), ("greedy", 9.0), ("random", 20.0)):
            rw = {"train_rewards": {"uav": [-3.0 + 0.1 * e + 0.05 * seed for e in range(20)],
                                    "bs": [-4.0 + 0.1 * e for e in range(20)]}}
            if algo in ("greedy", "random"):
                rw = {"eval_rewards": {"uav": -base / 5, "bs": -base / 4 + 0.1 * seed}}
            for k in (9, 12, 18):
                for f in (2, 4):
                    out.append(rec(algo, seed, base + 0.3 * k - f + 0.2 * seed, base / 2 + 0.1 * k,
                                   num_devices=k, hop1_subcarriers=f, tag="fig3", **rw,
                                   **({"trajectory": trajectory(k)} if f == 4 else {})))
                out.append(rec(algo, seed, base + 0.5 * k + 0.2 * seed, base / 2 + 0.1 * k,
                               num_devices=k, uav_compute=False, tag="fig4"))
            for big_l in (1, 2, 3, 4):
                for n in (1, 2):
                    out.append(rec(algo, seed, base + 4 / big_l + (n == 1) + 0.2 * seed, base / 2,
                                   hop2_subcarriers=big_l, noma_users=n, tag="fig5", **rw))
    return out


def assert_written(paths):
    png, pdf = paths
    assert png.suffix == ".png" and pdf.suffix == ".pdf"
    assert png.stat().st_size > 1000 and pdf.stat().st_size > 1000
    assert png.read_bytes()[:4] == b"\x89PNG" and pdf.read_bytes()[:4] == b"%PDF"


WHERE = {
    "fig1_rewards": {"tag": "fig5", "env.hop2_subcarriers": 3, "env.noma_users": 2},
    "fig2_trajectories": {"tag": "fig3"},
    "fig3_aoi_vs_devices": {"tag": "fig3"},
    "fig4_uav_compute": {"tag": {"fig3", "fig4"}, "env.hop1_subcarriers": 4},
    "fig5_aoi_vs_hop2": {"tag": "fig5"},
    "fig6_bs_aoi_vs_hop2_algos": {"tag": "fig5"},
}


@pytest.mark.parametrize("fn", [F.fig1_rewards, F.fig2_trajectories, F.fig3_aoi_vs_devices,
                                F.fig4_uav_compute, F.fig5_aoi_vs_hop2,
                                F.fig6_bs_aoi_vs_hop2_algos])
def test_each_figure_writes_png_and_pdf(fn, sweep, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one sweep, all data present: no warning
        assert_written(fn(sweep, tmp_path / "figs" / fn.__name__, where=WHERE[fn.__name__]))


def test_mixing_sweeps_warns(sweep, tmp_path):
    with pytest.warns(UserWarning, match="different settings"):
        F.fig6_bs_aoi_vs_hop2_algos(sweep, tmp_path / "mixed")


def test_figures_survive_missing_data(tmp_path):
    only = [rec("frl", 0, 5.0, 2.0)]
    with pytest.warns(UserWarning, match="no records"):
        assert_written(F.fig2_trajectories(only, tmp_path / "f2"))
    with pytest.warns(UserWarning, match="no records"):
        assert_written(F.fig1_rewards(only, tmp_path / "f1"))


def test_stem_with_dots_keeps_its_name(sweep, tmp_path):
    png, pdf = F.fig5_aoi_vs_hop2(sweep, tmp_path / "fig5.v2", where=WHERE["fig5_aoi_vs_hop2"])
    assert png.name == "fig5.v2.png" and pdf.name == "fig5.v2.pdf"


# ------------------------------------------------------------------ markdown, by hand
@pytest.fixture()
def small() -> list[RunRecord]:
    return [
        rec("frl", 0, 6.0, 3.0), rec("frl", 1, 8.0, 5.0),               # default setting
        rec("maddpg", 0, 10.0, 4.0), rec("maddpg", 1, 12.0, 6.0),
        rec("greedy", 0, 14.0, 7.0),
        rec("frl", 0, 9.0, 3.0, uav_compute=False), rec("frl", 1, 11.0, 3.0, uav_compute=False),
        rec("frl", 0, 5.0, 2.0, num_devices=9), rec("frl", 0, 4.0, 2.0, num_devices=9,
                                                     uav_compute=False),
        rec("frl", 0, 8.0, 3.0, noma_users=1), rec("frl", 1, 10.0, 3.0, noma_users=1),
    ]


def test_headline_claims_by_hand(small):
    claims = {c.name: c for c in headline_claims(small)}
    # FRL vs MADDPG, BS: only the default setting has both: 1 − 7/11
    c = claims["FRL vs MADDPG, mean AoI at the BS"]
    assert math.isclose(c.value, 1 - 7 / 11) and "36.4 %" in c.measured
    assert "7.00 vs 11.00" in c.measured and "1 matched setting)" in c.measured
    # UAV tier: 1 − 4/5
    assert math.isclose(claims["FRL vs MADDPG, mean AoI at the UAVs"].value, 0.2)
    # UAV compute vs relay-only at the highest K = 15: frl 7 vs 10
    c = claims["UAV compute vs relay-only at the highest K (frl)"]
    assert math.isclose(c.value, 0.3) and "30.0 % lower" in c.measured and "K = 15" in c.measured
    assert "not measured" in claims["UAV compute vs relay-only at the highest K (maddpg)"].measured
    assert "relay-only lower BS AoI at K ∈ [9]" in claims["where relay-only wins"].measured
    assert "UAV compute lower at K ∈ [15]" in claims["where relay-only wins"].measured
    # NOMA (7) vs OFDMA (9): 1 − 7/9
    c = claims["PD-NOMA (noma_users = 2) vs OFDMA (noma_users = 1)"]
    assert math.isclose(c.value, 1 - 7 / 9) and "22.2 % lower" in c.measured
    assert "rises in 2, falls in 0 of 2" in claims["AoI vs number of devices K"].measured


def test_results_table_by_hand(small):
    md = F.fig7_tables(small, actor_presets={"quick": (64,)})
    assert "default configuration" in md
    # frl: BS [6, 8] → 7.00 ± 12.71, UAV [3, 5] → 4.00 ± 12.71; greedy has one seed
    # one scenario: the bound (6.83 slots, docs/lower_bound.md) said once, above the table
    assert "Lower bound on BS AoI 6.83 slots." in md and "BS bound" not in md
    assert "| frl | 2 | 4.00 ± 12.71 | 7.00 ± 12.71 | – |" in md
    assert "| maddpg | 2 | 5.00 ± 12.71 | 11.00 ± 12.71 | – |" in md
    assert "| greedy | 1 | 7.00 ± n/a | 14.00 ± n/a | – |" in md
    assert md.index("| frl |") < md.index("| maddpg |") < md.index("| greedy |")
    assert "| quick | 64 | 10,134 | 30,720 | 972,864 |" in md


def test_results_table_of_some_policies_keeps_their_ratios(small):
    """``policies=`` drops the other policies' rows; the references' records still give the
    per-seed ratios (a figure whose other rows are another figure's table)."""
    md = F.results_table_markdown(small, by=("policy",), references=("greedy",),
                                  policies=("maddpg",), where={"env.num_devices": 15,
                                                               "env.uav_compute": True,
                                                               "env.noma_users": 2})
    rows = [line for line in md.splitlines() if line.startswith("| ") and "policy" not in line]
    assert len(rows) == 1 and rows[0].startswith("| maddpg |")
    assert rows[0].endswith("| 0.71 ± n/a |")  # seed 0 only: 10 / 14


def test_results_markdown_states_claims_with_verdicts(small, tmp_path):
    path = F.write_results_markdown(small, tmp_path / "docs" / "results.md",
                                    actor_presets={"quick": (64,)},
                                    figures={"Fig. 3": "figures/fig3.png"})
    text = path.read_text()
    # FRL vs MADDPG, default scenario, seeds 0, 1: 1 − 6/10 = 0.4, 1 − 8/12 = 1/3; mean 0.3667,
    # s = 0.0471, half-width 12.706 · s / √2 = 0.4235: [−5.7, +79.0] %, inconclusive
    assert ("| learned | default scenario, tuning seeds 0–1 | 7.00 | 11.00 | +36.7 % | "
            "[-5.7, +79.0] % |") in text
    # UAV compute vs relay-only at K = 15: 1 − 6/9, 1 − 8/11: mean 0.3030, [−8.2, +68.8] %
    assert ("| frl | K = 15 | 2 paired | 7.00 | 10.00 | +30.3 % | "
            "[-8.2, +68.8] %") in text
    # K = 9 has one seed: an effect, no interval, no verdict
    assert ("| frl | K = 9 | 1 paired | 5.00 | 4.00 | -25.0 % | n/a | "
            "n/a | **needs ≥ 2 seeds** |") in text
    # PD-NOMA vs OFDMA: 1 − 6/8, 1 − 8/10: mean 0.225, [−9.3, +54.3] %
    assert ("| frl | default scenario | 7.00 | 9.00 | +22.5 % | "
            "[-9.3, +54.3] %") in text
    # one comparison per table: named in the claim's heading, not in a column of every row
    assert "| a vs b |" not in text and "FRL vs MADDPG |" not in text
    for want in ("FRL ≈ 38 % better", "UAV compute ≈ 28 % better at high load",
                 "relay-only better below ≈ 16 devices", "NOMA better", "### Model claims",
                 "### Learner claims", "Measured on 11 run records of 3 policies.",
                 "![Fig. 3](figures/fig3.png)", "| BS / random | BS / greedy |"):
        assert want in text, want
    assert text.count("| **inconclusive** |") == 3  # the three two-seed rows above
    assert "| **agrees** |" not in text and "| **disagrees** |" not in text


def test_reference_setting_without_default():
    recs = [rec("frl", 0, 1.0, 1.0, num_devices=9), rec("frl", 0, 2.0, 1.0, num_devices=12),
            rec("maddpg", 0, 3.0, 1.0, num_devices=12)]
    chosen, diff = F.reference_setting(recs)
    assert diff == {"num_devices": 12} and {r.algo for r in chosen} == {"frl", "maddpg"}
