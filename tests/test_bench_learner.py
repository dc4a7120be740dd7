"""``experiments/bench_learner.py``'s interface (its numbers are measured, never tested here)."""

from __future__ import annotations

import json

import pytest
import torch

from test_experiments import load_script


def _bench():
    return load_script("bench_learner")


@pytest.mark.parametrize("learning", ["default", "quick_prior"])
def test_json_last_line_and_record(tmp_path, capsys, learning):
    out = tmp_path / "bench.json"
    threads = torch.get_num_threads()
    try:
        _bench().main(["--algo", "frl", "--net", "quick", "--batch", "8", "--seconds", "0.01",
                       "--learning", learning, "--json", "--breakdown", "2", "--out", str(out)])
    finally:
        torch.set_num_threads(threads)
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert json.loads(out.read_text()) == last
    (row,) = last["rows"]
    assert (row["algo"], row["net"], row["learning"], row["batch"]) == ("frl", "quick", learning, 8)
    assert row["updates_per_s"] > 0 and last["threads"] == 1
    parts = row["ms_per_update"]  # the parts are inside the whole update
    assert {"update", "critic_loss", "backward_step_critic", "soft_update"} <= set(parts)
    assert parts["critic_loss"] + parts["backward_step_critic"] < parts["update"]


def test_quick_learning_is_the_profiles():
    cfg, hyper = _bench().learner_options("frl", "quick_prior")
    assert hyper["critic_arch"] == "device_select" and hyper["learn"] == ["score"]
    assert hyper["prior"] == "greedy" and hyper["critic_warmup"] == 0
    assert "name" not in hyper and cfg.num_devices == 15


def test_bad_values_are_refused(capsys):
    with pytest.raises(SystemExit):
        _bench().main(["--batch", "0"])
    assert "--batch" in capsys.readouterr().err


def test_reference_row_and_refusal(tmp_path, capsys):
    threads = torch.get_num_threads()
    try:
        _bench().main(["--algo", "frl", "--net", "quick", "--batch", "8", "--seconds", "0.02",
                       "--reference", "--repeats", "2", "--json", "--out", ""])
    finally:
        torch.set_num_threads(threads)
    (row,) = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rows"]
    assert row["reference_updates_per_s"] > 0
    assert row["speedup"] == pytest.approx(row["updates_per_s"] / row["reference_updates_per_s"])
    with pytest.raises(SystemExit):
        _bench().main(["--reference", "--learning", "quick", "--algo", "frl"])
    assert "--reference" in capsys.readouterr().err


def test_reference_starts_from_the_learners_weights_and_schedule():
    bench = _bench()
    learner, batch = bench.make("frl", "quick", "default", 8)
    ref = bench.reference_for(learner)
    assert (ref.policy_delay, ref.federation_every, ref.tau) == (2, 10, learner.tau)
    w = learner.loss.uav_actor_params.get(("module", "body", "layers", "0", "weight"))
    torch.testing.assert_close(ref.nets["uav_actor"][0][0], w.detach())   # both [n, in, out]
    g = learner.loss.global_critic_params.get(("module", "0", "weight"))   # nn.Linear layout
    torch.testing.assert_close(ref.nets["global"][0][0], g.detach().transpose(1, 2))
    assert ref.nets["uav_actor"][0][0].data_ptr() != w.data_ptr()    # its own copy
