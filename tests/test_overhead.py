"""Overhead table of SPEC §12: parameter counts against torch, bit counts by hand."""

from __future__ import annotations

import pytest
import torch

from uavmec.analysis.overhead import mlp_param_count, overhead_bits, overhead_markdown
from uavmec.env.config import EnvConfig


def torch_mlp(sizes):
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [torch.nn.Linear(a, b), torch.nn.ReLU()]
    return torch.nn.Sequential(*layers[:-1])


@pytest.mark.parametrize("hidden", [(64,), (64, 64), (256, 128), (2048, 1024, 512)])
def test_actor_params_match_torch(hidden):
    cfg = EnvConfig()
    sizes = [cfg.uav_obs_dim, *hidden, cfg.uav_action_dim]
    want = sum(p.numel() for p in torch_mlp(sizes).parameters())
    assert mlp_param_count(sizes) == want
    assert overhead_bits(cfg, actor_hidden=hidden)["actor_params"] == want


def test_default_sizes_by_hand():
    o = overhead_bits(EnvConfig(), actor_hidden=(64,))
    # s_U = 8K + 2M + 5 = 135, S = K(9 + M) + 7M + 2ML + 1 = 276
    assert (o["uav_obs_dim"], o["state_dim"], o["uav_action_dim"]) == (135, 276, 22)
    assert o["maddpg_bits_per_step"] == 16 * 4 * 135 + 16 * 5 * 276 == 30_720
    # P = 135·64 + 64 + 64·22 + 22 = 10 134
    assert o["actor_params"] == 10_134
    assert o["frl_bits_per_round"] == 16 * 10_134 + 16 * 5 * 10_134 == 972_864


def test_paper_preset_by_hand():
    o = overhead_bits(EnvConfig(), actor_hidden=(2048, 1024, 512))
    p = 135 * 2048 + 2048 + 2048 * 1024 + 1024 + 1024 * 512 + 512 + 512 * 22 + 22
    assert o["actor_params"] == p == 2_912_790
    assert o["frl_bits_per_round"] == 16 * 6 * p


def test_sizes_follow_the_config():
    cfg = EnvConfig.from_dict(num_uavs=3, num_devices=9, hop2_subcarriers=2)
    o = overhead_bits(cfg, actor_hidden=(32,))
    s_u = 8 * 9 + 2 * 3 + 5
    s = 9 * (9 + 3) + 7 * 3 + 2 * 3 * 2 + 1  # compact global state K(9+M) + 7M + 2ML + 1
    assert o["maddpg_bits_per_step"] == 16 * 2 * s_u + 16 * 3 * s
    a = 2 + 9 + 1 + 2 + 1
    assert o["actor_params"] == s_u * 32 + 32 + 32 * a + a
    assert o["frl_bits_per_round"] == 16 * 4 * o["actor_params"]


def test_markdown_table():
    md = overhead_markdown(EnvConfig(), actor_presets={"quick": (64,), "paper": (2048, 1024, 512)})
    assert "| quick | 64 | 10,134 | 30,720 | 972,864 |" in md
    assert "2,912,790" in md and "279,627,840" in md


def test_rejects_bad_sizes():
    with pytest.raises(ValueError):
        mlp_param_count([5])
    with pytest.raises(ValueError):
        mlp_param_count([5, 0, 2])
