"""Small scenarios worked by hand: one UAV over one device, fixed sizes (SPEC §3, §8)."""

from __future__ import annotations

import math

import pytest
import torch

from uavmec import make_env


def _one_pair(**extra):
    # UAV hovers above the device, both over the BS: every rate is the best possible.
    # hop 1: 2e4·log2(1 + 4000) = 239 312 bits/slot; hop 2: 2e4·log2(1 + 1.6e5) = 345 924 bits.
    base = dict(num_uavs=1, num_devices=1, hop1_subcarriers=1, hop2_subcarriers=1,
                noma_users=1, fading=False, task_cycles=[3e6, 3e6],
                layout={"devices": [[100.0, 100.0]], "uavs": [[100.0, 100.0]]})
    base.update(extra)
    return make_env(seed=0, **base)


def _run(env, steps):
    td = env.reset()
    c = env.cfg
    act_u = torch.ones(1, c.uav_action_dim)
    act_u[0, :2] = 0.0  # hover
    aoi_u, aoi_b = [], []
    for _ in range(steps):
        td["uav", "action"] = act_u.clone()
        td["bs", "action"] = torch.ones(1, c.bs_action_dim)
        td = env.step(td)["next"]
        aoi_u.append(td["info", "aoi_uav"].item())
        aoi_b.append(td["info", "aoi_bs"].item())
    return aoi_u, aoi_b


def test_four_stage_sawtooth_period_four():
    # 20 KB = 163 840 bits < 239 312: upload 1 slot; 1.5e6 cycles < 5e6: UAV 1 slot;
    # D' = 0.55·163 840 = 90 112 bits < 345 924: forward 1 slot; 1.5e6 < 3e7: BS 1 slot.
    env = _one_pair(task_data_kb=[20, 20])
    aoi_u, aoi_b = _run(env, 16)
    # task k generated at 4k: uploaded at the end of slot 4k, delivered at the end of 4k+3
    assert aoi_b == [1, 2, 3, 4, 5, 6, 7, 4, 5, 6, 7, 4, 5, 6, 7, 4]
    assert aoi_u == [1, 2, 3, 4, 1, 2, 3, 4, 1, 2, 3, 4, 1, 2, 3, 4]
    # steady-state mean BS AoI = (4+5+6+7)/4 = 5.5 = q + S − S²/(2q) − ½ with q = S = 4
    assert sum(aoi_b[7:15]) / 8 == 5.5


def test_two_slot_upload_stretches_period():
    # 50 KB = 409 600 bits > 239 312 bits/slot: the upload needs 2 slots, period 5
    env = _one_pair(task_data_kb=[50, 50])
    aoi_u, aoi_b = _run(env, 15)
    # upload slots 0–1, UAV 2, forward 3 (225 280 bits), BS 4: delivered at the end of 5k+4
    assert aoi_b == [1, 2, 3, 4, 5, 6, 7, 8, 9, 5, 6, 7, 8, 9, 5]
    assert aoi_u == [1, 2, 3, 4, 5, 6, 2, 3, 4, 5, 6, 2, 3, 4, 5]
    # steady state: mean of 5..9 = 7 = q + S − S²/(2q) − ½ with q = S = 5
    assert sum(aoi_b[9:14]) / 5 == 7.0


def test_relay_only_period_three():
    env = _one_pair(task_data_kb=[20, 20], uav_compute=False)
    aoi_u, aoi_b = _run(env, 12)
    # upload, forward D (163 840 < 345 924 bits), BS all C: 3 slots
    assert aoi_b == [1, 2, 3, 4, 5, 3, 4, 5, 3, 4, 5, 3]
    assert aoi_u == [1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3]


def test_out_of_coverage_device_is_never_served():
    env = _one_pair(task_data_kb=[20, 20], coverage_radius_m=10.0,
                    layout={"devices": [[10.0, 10.0]], "uavs": [[100.0, 100.0]]})
    aoi_u, aoi_b = _run(env, 10)
    assert aoi_u == [float(t) for t in range(1, 11)] and aoi_b == aoi_u


def test_carry_over_of_partial_uploads():
    # 30 KB = 245 760 bits: slot 1 leaves 245 760 − 239 312 = 6 448 bits, finished in slot 2
    env = _one_pair(task_data_kb=[30, 30])
    env.reset()
    c = env.cfg
    td = env.reset()
    td["uav", "action"] = torch.cat([torch.zeros(1, 2), torch.ones(1, c.uav_action_dim - 2)], -1)
    td["bs", "action"] = torch.ones(1, c.bs_action_dim)
    env.step(td)
    rate = 2e4 * math.log2(1 + 4000)
    assert env.state.remaining.item() == pytest.approx(30 * 8192 - rate, rel=1e-4)
    assert env.state.stage.item() == 0 and env.state.owner.item() == 0
