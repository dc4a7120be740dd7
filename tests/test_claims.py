"""Claim rows (effect, 95 % CI, verdict) by hand and from real run records.

The fast test runs real tiny jobs in-process (heuristics on a grid of settings, tiny
FRL/MADDPG trainings, from scratch and on the greedy prior, two seeds each) and builds
the results page from their records; the slow test runs the whole smoke reproduction
(``make reproduce-figures PROFILE=smoke``) and checks every figure, table and claim row.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from hydra import compose

from uavmec.analysis.claims import all_claims, claims_markdown, learner_claims, model_claims
from uavmec.analysis.results import make_record
from uavmec.analysis.stats import MAGNITUDE_VERDICTS, VERDICTS
from uavmec.env.config import EnvConfig
from uavmec.sweeps import figures as XF
from uavmec.sweeps import runs as R

from test_experiments import load_reproduce  # tests/ is on sys.path under pytest

ROOT = Path(__file__).resolve().parents[1]
EFFECT = re.compile(r"^[+-]\d+\.\d %$")
CI = re.compile(r"^\[[+-]\d+\.\d, [+-]\d+\.\d\] %$")


def rec(algo, seed, aoi_bs, *, prior=None, **env):
    extra = {"eval_seed": seed + 1_000_003}
    if prior:
        extra["algo_config"] = {"name": algo, "prior": prior}
    return make_record(algo=algo, seed=seed, cfg=EnvConfig.from_dict(env), aoi_uav=aoi_bs / 2,
                       aoi_bs=aoi_bs, extra=extra)


def claim_rows(page: str) -> list[list[str]]:
    """The cells of every claim row of a results page (the tables under ``## Claims``)."""
    section = page.split("## Claims", 1)[1].split("\n## ", 1)[0]
    rows, header, pair = [], [], ""
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("**"):  # **claim** (a vs b; 3 paired seeds) — paper: …
            name, _, rest = line[2:].partition("**")
            named = [v for v in rest.split(" — ")[0].strip(" ()").split("; ") if v]
            seeds = [v.removesuffix(" seeds") for v in named if v.endswith(" seeds")]
            pair = next((v for v in named if not v.endswith(" seeds")), name)
        elif line.startswith("| policy |"):
            header = cells
        elif line.startswith("| "):
            # what the whole table shares is named above it, not a column: put it back
            if "a vs b" not in header:
                cells.insert(2, pair)
            if "seeds" not in header:
                cells.insert(3, seeds[0])
            rows.append(cells)
    return rows


def check_claim_rows(page: str) -> list[list[str]]:
    """Every claim row has an effect, a CI and a verdict (two seeds: never "needs ≥ 2")."""
    rows = claim_rows(page)
    assert rows, "no claim rows"
    for cells in rows:
        assert len(cells) in (10, 12), cells  # 12: the paper gives a number for this claim
        effect, ci = cells[6], cells[7]
        word = cells[9].split(" ⚠ ")[0].strip("*")
        if len(cells) == 12:
            assert cells[11] in MAGNITUDE_VERDICTS, cells
            assert (cells[10] == "–") == (cells[11] == "–"), cells
        if effect.startswith(("K*", "no crossing")):  # the crossing row: K* and its interval
            assert ci.startswith("[") or ci.startswith("none in"), cells
        else:
            assert EFFECT.match(effect), cells
            assert CI.match(ci), cells
            lo, hi = (float(v) for v in ci.strip("[] %").split(", "))
            assert lo <= float(effect.rstrip(" %")) <= hi, cells
        assert word in VERDICTS[:3], cells
    return rows


# ----------------------------------------------------------------------------- by hand
def test_crossing_by_hand():
    """Relay-only 11 % better at K = 9, UAV compute 20 % better at K = 18: K* by hand."""
    recs = []
    for s, d in enumerate((0.0, 0.2, -0.2)):
        recs += [rec("greedy", s, 10.0 + d, num_devices=9),
                 rec("greedy", s, 9.0 + d, num_devices=9, uav_compute=False),
                 rec("greedy", s, 12.0 + d, num_devices=18),
                 rec("greedy", s, 15.0 + d, num_devices=18, uav_compute=False)]
    rows = {(r.claim, r.setting): r for r in model_claims(recs)}
    k9 = rows[("UAV compute vs relay-only", "K = 9")]
    k18 = rows[("UAV compute vs relay-only", "K = 18")]
    m9 = sum(1 - (10 + d) / (9 + d) for d in (0.0, 0.2, -0.2)) / 3
    m18 = sum(1 - (12 + d) / (15 + d) for d in (0.0, 0.2, -0.2)) / 3
    assert k9.effect.effect == pytest.approx(m9) and k18.effect.effect == pytest.approx(m18)
    assert k9.expected_sign == -1 and k9.verdict == "agrees"     # relay-only better below 16
    assert k18.expected_sign == 1 and k18.verdict == "agrees"    # UAV compute better above
    cross = rows[("UAV compute vs relay-only: crossing", "K ∈ {9, 18}")]
    k_star = 9 + 9 * (0 - m9) / (m18 - m9)                        # ≈ 12.2
    assert cross.effect_text == f"K* ≈ {k_star:.1f}" and cross.verdict == "agrees"
    lo, hi = (float(v) for v in cross.ci_text.strip("[]").split(", "))
    assert lo < k_star < hi and hi - lo < 1.0                    # narrow bands, narrow interval
    # AoI vs K: unpaired (different devices, different episodes)
    k = rows[("AoI vs number of devices K", "default scenario")]
    assert not k.effect.paired and k.a == "K = 9" and k.b == "K = 18"
    assert k.effect.effect == pytest.approx(1 - 10 / 12) and k.verdict == "agrees"


def test_crossing_the_other_way_disagrees():
    recs = []
    for s, d in enumerate((0.0, 0.1, -0.1)):
        recs += [rec("static", s, 9.0 + d, num_devices=9),
                 rec("static", s, 10.0 + d, num_devices=9, uav_compute=False),
                 rec("static", s, 15.0 + d, num_devices=18),
                 rec("static", s, 12.0 + d, num_devices=18, uav_compute=False)]
    rows = {r.claim: r for r in model_claims(recs) if r.claim.endswith("crossing")}
    assert rows["UAV compute vs relay-only: crossing"].verdict == "disagrees"


def test_pooled_and_learner_rows_by_hand():
    recs = []
    for s in (0, 1, 2):
        for big_l in (1, 3):
            recs += [rec("greedy", s, 10.0 + s + 2 / big_l, hop2_subcarriers=big_l),
                     rec("greedy", s, 11.0 + s + 2 / big_l, hop2_subcarriers=big_l, noma_users=1)]
        recs += [rec("frl", s, 8.0 + 0.1 * s), rec("maddpg", s, 10.0 + 0.1 * s),
                 rec("frl", s, 9.0, prior="greedy"), rec("maddpg", s, 9.0 + (s - 1) * 0.5,
                                                          prior="greedy")]
    rows = all_claims(recs)
    noma = [r for r in rows if r.claim == "PD-NOMA vs OFDMA"]
    assert [r.setting for r in noma] == ["L = 1", "default scenario", "pooled over 2 settings (L ∈ {1, 3})"]
    pooled = noma[-1]
    # per seed: a = mean(10 + s + 2, 10 + s + 2/3), b = a + 1
    want = [1 - (11.0 + s + 1 / 3) / (12.0 + s + 1 / 3) for s in (0, 1, 2)]
    assert pooled.effect.paired and pooled.effect.n == 3
    assert pooled.effect.effect == pytest.approx(sum(want) / 3) and pooled.verdict == "agrees"
    learn = {r.claim: r for r in learner_claims(recs)}
    frl = learn["FRL vs MADDPG"]
    assert frl.setting == "default scenario, tuning seeds 0–2" and frl.verdict == "agrees"
    assert frl.effect.effect == pytest.approx(sum(1 - (8 + 0.1 * s) / (10 + 0.1 * s)
                                                  for s in (0, 1, 2)) / 3)
    prior = learn["FRL+prior vs MADDPG+prior"]
    assert prior.verdict == "inconclusive" and prior.effect.low < 0 < prior.effect.high
    md = claims_markdown(rows)
    assert "### Model claims" in md and "### Learner claims" in md
    # a single seed: an effect without interval, and no verdict
    one = [r for r in all_claims([x for x in recs if x.seed == 0]) if r.effect is not None]
    assert one and all(r.verdict == "needs ≥ 2 seeds" and not r.effect.has_ci for r in one)


def test_learner_claims_keep_fresh_seeds_apart_from_tuning_seeds():
    """FRL 20 % better than MADDPG on the tuning seeds 0–2 and 10 % worse on the fresh seeds
    100–102: two rows, each on its own seeds (pooling would hide that the result did not
    carry to seeds nobody tuned on)."""
    recs = []
    for s, d in enumerate((0.0, 0.01, -0.01)):
        recs += [rec("maddpg", s, 10.0), rec("frl", s, 8.0 + d),
                 rec("maddpg", 100 + s, 10.0), rec("frl", 100 + s, 11.0 + d)]
    rows = [r for r in learner_claims(recs) if r.claim == "FRL vs MADDPG"]
    assert [r.setting for r in rows] == ["default scenario, tuning seeds 0–2",
                                         "default scenario, fresh seeds 100–102"]
    assert rows[0].verdict == "agrees" and rows[0].effect.n == 3
    assert rows[1].verdict == "disagrees"
    assert rows[1].effect.effect == pytest.approx(-0.1, abs=1e-3)


def test_learner_claims_of_another_track_are_their_own_rows():
    """Runs of ``learning=paper`` at the quick profile (``frl[paper]``) are compared with each
    other, apart from the profile's own track, and flagged where both failed (≥ 0.9× random)."""
    def tracked(algo, seed, aoi_bs):
        return make_record(algo=algo, seed=seed, cfg=EnvConfig(), aoi_uav=aoi_bs / 2,
                           aoi_bs=aoi_bs, extra={"eval_seed": seed + 1_000_003,
                                                 "learning": "paper", "profile": "quick"})
    recs = []
    for s, d in enumerate((0.0, 0.5, -0.5)):
        recs += [tracked("frl", 100 + s, 20.0 + d), tracked("maddpg", 100 + s, 25.0 + d),
                 rec("random", 100 + s, 21.0)]
    rows = {r.claim: r for r in learner_claims(recs)}
    row = rows["FRL [paper] vs MADDPG [paper]"]
    assert row.setting == "default scenario, fresh seeds 100–102" and row.verdict == "agrees"
    assert "frl[paper]" in row.failed and "maddpg[paper]" in row.failed
    assert "FRL vs MADDPG" not in rows


def test_magnitude_verdicts_by_hand():
    """FRL 20 % ± 2 % better than MADDPG: the direction agrees, the paper's 38 % is outside
    the interval (refuted); 36–40 % better: consistent. UAV compute 28 % better at K = 24:
    consistent; at K = 18 no magnitude is claimed. The crossing between K = 9 and 24 at
    K* ≈ 16 with the paper's 16 inside its interval: consistent; a crossing at K* ≈ 13 with
    a tight interval: refuted."""
    def frl_rows(gain: float):
        recs = []
        for s, d in enumerate((0.0, 0.02, -0.02)):
            recs += [rec("maddpg", s, 10.0), rec("frl", s, 10.0 * (1 - gain - d))]
        return {r.claim: r for r in learner_claims(recs)}["FRL vs MADDPG"]
    low = frl_rows(0.20)
    assert low.verdict == "agrees" and low.magnitude == "+38.0 %"
    assert low.magnitude_verdict == "magnitude refuted"
    assert frl_rows(0.38).magnitude_verdict == "magnitude consistent"
    recs = []
    for s, d in enumerate((0.0, 0.3, -0.3)):
        recs += [rec("greedy", s, 10.0 + d, num_devices=9),
                 rec("greedy", s, 9.0 + d, num_devices=9, uav_compute=False),
                 rec("greedy", s, 12.0, num_devices=18),
                 rec("greedy", s, 12.4 + d, num_devices=18, uav_compute=False),
                 rec("greedy", s, 0.72 * (20.0 + d), num_devices=24),
                 rec("greedy", s, 20.0 + d, num_devices=24, uav_compute=False)]
    rows = {(r.claim, r.setting): r for r in model_claims(recs)}
    k24 = rows[("UAV compute vs relay-only", "K = 24")]
    assert k24.magnitude == "+28.0 %" and k24.magnitude_verdict == "magnitude consistent"
    assert rows[("UAV compute vs relay-only", "K = 18")].magnitude_verdict == "–"
    cross = rows[("UAV compute vs relay-only: crossing", "K ∈ {9, 18, 24}")]
    assert cross.magnitude == "K ≈ 16" and cross.magnitude_verdict == "magnitude consistent"
    md = claims_markdown(list(rows.values()))
    assert "magnitude consistent" in md
    tight = [r for r in recs if not (r.get("num_devices") == 18)]
    for s in (0, 1, 2):
        tight += [rec("greedy", s, 12.0, num_devices=18),
                  rec("greedy", s, 14.0, num_devices=18, uav_compute=False)]
    cross = [r for r in model_claims(tight) if r.claim.endswith("crossing")][0]
    assert cross.effect_text.startswith("K* ≈ 1") and cross.magnitude_verdict == "magnitude refuted"


def test_failed_learner_rows_are_flagged():
    """A learned policy at ≥ 0.9× random's BS AoI on the same seeds is flagged on the rows
    it enters; one clearly below is not."""
    recs = []
    for s in (0, 1, 2):
        recs += [rec("random", s, 20.0), rec("random", s, 20.0, noma_users=1),
                 rec("frl", s, 19.0 + 0.1 * s), rec("frl", s, 19.5, noma_users=1),
                 rec("maddpg", s, 12.0 + 0.1 * s), rec("maddpg", s, 12.5, noma_users=1)]
    rows = model_claims(recs) + learner_claims(recs)
    noma = {r.policy: r for r in rows if r.claim == "PD-NOMA vs OFDMA"
            and r.setting == "default scenario"}
    assert noma["frl"].failed.startswith("frl 0.9") and noma["maddpg"].failed == ""
    vs = [r for r in rows if r.claim == "FRL vs MADDPG"][0]
    assert "frl" in vs.failed and "maddpg" not in vs.failed
    assert "⚠ learner failed: frl" in claims_markdown(rows)


# ----------------------------------------------------------------------------- real records
TINY = ["env.num_devices=4", "env.num_uavs=2", "env.episode_slots=20", "profile=smoke",
        "profile.eval_episodes=2", "profile.iterations=2", "profile.warmup_iters=1",
        "profile.updates_per_iter=1", "profile.num_envs=2", "profile.steps_per_iter=10",
        "profile.eval_every=2", "profile.checkpoint_every=2"]
SETTINGS = ([], ["env.noma_users=1"], ["env.hop2_subcarriers=1"],
            ["env.hop2_subcarriers=1", "env.noma_users=1"], ["env.uav_compute=false"],
            ["env.num_devices=6"], ["env.num_devices=6", "env.uav_compute=false"],
            ["env.hop1_subcarriers=2"])


def test_results_page_from_real_tiny_records(tmp_path):
    """Real jobs (run_job, in-process): every claim row has an effect, a CI and a verdict."""
    store = R.ResultStore(tmp_path)
    jobs = []
    for seed in (0, 1):
        for extra in SETTINGS:
            for algo in ("greedy", "static"):
                jobs.append([f"algo={algo}", f"seed={seed}", *extra])
        for algo in ("frl", "maddpg"):
            jobs.append([f"algo={algo}", f"seed={seed}"])
            jobs.append([f"algo={algo}", "learning=paper_prior", f"seed={seed}"])
    with R.compose_context():
        for over in jobs:
            cfg = compose("sweep", overrides=[*TINY, f"results_dir={tmp_path}",
                                              "experiment_name=tiny", *over])
            assert R.run_job(cfg)["status"] == "ran"
        label = R.spec_from_cfg(cfg).profile_name
    records, missing = XF.figure_records(store, label, "tiny")
    assert not missing and len(records) == len(jobs)
    assert {r.policy for r in records} == {"greedy", "static", "frl", "maddpg", "frl+prior",
                                           "maddpg+prior"}
    commit = R.code_version()
    assert all(r.extra["commit"] == commit for r in records)  # each names the commit it ran at
    page = XF.results_page({"tiny": records}, label=label, figure_paths={},
                           docs_path=tmp_path / "results.md")
    rows = check_claim_rows(page)
    claims = {r[2] for r in rows}
    assert {"PD-NOMA vs OFDMA", "UAV compute vs relay-only", "FRL vs MADDPG",
            "FRL+prior vs MADDPG+prior", "F = 4 vs F = 2", "L = 3 vs L = 1",
            "K = 4 vs K = 6"} <= claims, claims
    for policy in ("greedy", "static"):
        assert any(r[0] == policy and r[2] == "PD-NOMA vs OFDMA" for r in rows)
    # the reference table puts every policy side by side, with ratios to random and greedy
    table = page.split("### Results", 1)[1].split("\n### ", 1)[0]
    assert "Every row over 2 seeds; lower bound" in table  # what they share, said once
    for policy in ("frl", "frl+prior", "maddpg", "maddpg+prior", "greedy", "static"):
        assert f"\n| {policy} | " in table, policy
    assert "| 1.00 ± 0.00 |" in table  # greedy / greedy


@pytest.mark.slow
def test_smoke_reproduction_end_to_end(tmp_path):
    """``reproduce_figures.py profile=smoke`` (conf/reproduce/smoke.yaml) on real runs: every
    experiment's figure, the results page with a verdict on every claim row, and nothing
    written to the committed figures/ and docs/results.md."""
    committed = {p: p.stat().st_mtime_ns for p in [ROOT / "docs" / "results.md",
                                                   *(ROOT / "figures").glob("fig*.png")]}
    mod = load_reproduce()
    settings = mod.reproduce_settings("smoke")
    assert all(v.startswith("outputs/") for v in settings["outputs"].values())
    out = {"results_dir": tmp_path / "results", "figures_dir": tmp_path / "figures",
           "docs": tmp_path / "results.md"}
    # fig. 12's BenchMARL runs need a Python with the extra (.venv-benchmarl): without one,
    # every other experiment
    names = [e for e in XF.EXPERIMENTS
             if mod.python_for({"benchmarl"}) is not None or e != "fig12_benchmarl_baselines"]
    out["experiments"] = ",".join(names)
    assert mod.main(["profile=smoke", *(f"{k}={v}" for k, v in out.items())]) == 0
    for name in names:
        png = out["figures_dir"] / f"{name}.png"
        assert png.read_bytes()[:4] == b"\x89PNG", name
    page = out["docs"].read_text()
    rows = check_claim_rows(page)
    assert len(rows) >= 20
    assert {"greedy", "static", "frl", "maddpg", "learned"} <= {r[0] for r in rows}
    for part in ("### Model claims", "### Learner claims", "FRL+prior vs MADDPG+prior",
                 "UAV compute vs relay-only: crossing", "How this was produced", "Fig. 8"):
        assert part in page, part
    assert {p: p.stat().st_mtime_ns for p in committed} == committed
    # make figures: the same page again from the records, without training
    before = {p.name for p in (out["results_dir"] / "records").glob("*.json")}
    assert mod.main(["profile=smoke", "aggregate_only=true",
                     *(f"{k}={v}" for k, v in out.items())]) == 0
    assert {p.name for p in (out["results_dir"] / "records").glob("*.json")} == before
    assert math.isclose(len(claim_rows(out["docs"].read_text())), len(rows))
