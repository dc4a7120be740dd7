"""Physics functions against the reference cases and SPEC formulas worked by hand."""

from __future__ import annotations

import math

import torch

from uavmec.physics import (allocate_subcarriers, bs_cpu_shares, displacement, fifo_service,
                            hop1_match, hop1_rates, hop2_rates, move_uavs, split_power)

f64 = torch.float64


def _t(x):
    return torch.tensor(x, dtype=f64)


def test_hop1_reference_case(reference_cases):
    c = reference_cases["physics"]["hop1"]
    gain, bits = hop1_rates(_t(c["uav_xy"]), _t(c["dev_xy"]), altitude=c["altitude"],
                            beta0=c["beta0"], power=c["rho"], noise=c["noise"],
                            bandwidth=c["bandwidth"], slot=c["slot"])
    assert gain.shape == (4, 6) and bits.shape == (4, 6)
    assert torch.allclose(gain, _t(c["gain"]), rtol=1e-4, atol=0)
    assert torch.allclose(bits, _t(c["rate_bits_per_slot"]), rtol=1e-4, atol=0)


def test_hop2_reference_case(reference_cases):
    c = reference_cases["physics"]["hop2"]
    sinr, bits = hop2_rates(_t(c["gain"]), _t(c["power"]), torch.tensor(c["alloc"]),
                            noise=c["noise"], bandwidth=c["bandwidth"], slot=c["slot"])
    want = _t(c["sinr"])
    assert torch.allclose(sinr, want, rtol=1e-4, atol=1e-12)
    assert torch.allclose(bits, _t(c["rate_bits_per_slot"]), rtol=1e-4, atol=1e-9)


def test_hop1_rate_by_hand_and_batched():
    # device straight below a 50 m UAV: g = 1e-5/2500, rate = 20e6·log2(1+0.1g/1e-13)·1e-3
    uav = torch.zeros(3, 2, 1, 2, dtype=f64)
    dev = torch.zeros(3, 2, 1, 2, dtype=f64)
    gain, bits = hop1_rates(uav, dev, altitude=50.0, beta0=1e-5, power=0.1, noise=1e-13,
                            bandwidth=20e6, slot=1e-3)
    assert gain.shape == (3, 2, 1, 1)
    assert math.isclose(gain[0, 0, 0, 0].item(), 4e-9, rel_tol=1e-12)
    assert math.isclose(bits[0, 0, 0, 0].item(), 2e4 * math.log2(1 + 4000), rel_tol=1e-12)


def test_hop2_sic_two_users_by_hand():
    # one subcarrier, UAV 0 strong, UAV 1 weak: strong sees the weak as interference
    gain = _t([[4e-9], [1e-9]])
    power = _t([[0.5], [1.0]])
    sinr, bits = hop2_rates(gain, power, torch.tensor([[True], [True]]), noise=1e-13,
                            bandwidth=1e6, slot=1e-3)
    assert math.isclose(sinr[0, 0].item(), 4e-9 * 0.5 / (1e-9 + 1e-13), rel_tol=1e-12)
    assert math.isclose(sinr[1, 0].item(), 1e-9 / 1e-13, rel_tol=1e-12)
    assert math.isclose(bits[1].item(), 1e3 * math.log2(1 + 1e4), rel_tol=1e-12)


def test_hop2_equal_gains_higher_index_is_weaker():
    gain = _t([[1e-9], [1e-9]])
    power = _t([[1.0], [1.0]])
    sinr, _ = hop2_rates(gain, power, torch.tensor([[True], [True]]), noise=1e-13,
                         bandwidth=1e6, slot=1e-3)
    assert math.isclose(sinr[0, 0].item(), 1e-9 / (1e-9 + 1e-13), rel_tol=1e-12)
    assert math.isclose(sinr[1, 0].item(), 1e4, rel_tol=1e-12)


def test_displacement_rescaled_to_max_step():
    d = displacement(_t([[1.0, 1.0], [0.3, 0.4]]), max_step=2.0)
    assert torch.allclose(torch.linalg.vector_norm(d, dim=-1), _t([2.0, 1.0]))
    assert torch.allclose(d[0], _t([math.sqrt(2), math.sqrt(2)]))


def test_collision_rule_reverts_everyone_involved():
    # UAV 0 moves toward UAV 1 (which hovers) and would end 9 m away: both revert
    xy = _t([[0.0, 0.0], [12.0, 0.0], [100.0, 100.0]])
    move = _t([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    new, blocked = move_uavs(xy, move, max_step=3.0, area=200.0, min_separation=10.0)
    assert blocked.tolist() == [True, True, False]
    assert torch.allclose(new[:2], xy[:2]) and torch.allclose(new[2], _t([100.0, 103.0]))


def test_collision_rule_cascades_over_rounds():
    # round 1: UAV 1 (10.5 → 9.5) comes 9.5 m from UAV 0 (hovering at 0): both revert;
    # round 2: UAV 1 back at 10.5 is 9.6 m from UAV 2's proposal (20.6 → 20.1): 2 reverts too
    xy = _t([[0.0, 0.0], [10.5, 0.0], [20.6, 0.0]])
    move = _t([[0.0, 0.0], [-1.0, 0.0], [-0.5, 0.0]])
    new, blocked = move_uavs(xy, move, max_step=1.0, area=200.0, min_separation=10.0)
    assert blocked.tolist() == [True, True, True]
    assert torch.allclose(new, xy)
    # without UAV 0's interference nothing is blocked
    xy2 = _t([[0.0, 50.0], [10.5, 0.0], [20.6, 0.0]])
    new, blocked = move_uavs(xy2, move, max_step=1.0, area=200.0, min_separation=10.0)
    assert blocked.tolist() == [False, False, False]
    assert math.isclose(new[2, 0].item(), 20.1, rel_tol=1e-12)


def test_positions_clipped_to_area():
    new, _ = move_uavs(_t([[199.5, 0.5]]), _t([[1.0, -1.0]]), max_step=2.0, area=200.0,
                       min_separation=10.0)
    assert new.min() >= 0 and new.max() <= 200.0


def test_hop1_matching_order_and_ties():
    # 2 UAVs × 4 devices, F = 2; device 3 ineligible
    score = _t([[0.9, 0.5, 0.5, 1.0], [0.9, 0.8, 0.1, 1.0]])
    eligible = torch.tensor([[True, True, True, False], [True, True, True, False]])
    assign = hop1_match(score, eligible, num_subcarriers=2)
    # pairs by (−score, m, k): (0.9,m0,k0), (0.9,m1,k0), (0.8,m1,k1), ... → k0→m0, k1→m1
    assert assign.tolist() == [0, 1, -1, -1]
    assign = hop1_match(score, eligible, num_subcarriers=3)
    assert assign.tolist() == [0, 1, 0, -1]  # k2 best: (0.5, m0)
    # equal scores: lower UAV, then lower device
    assign = hop1_match(torch.zeros(2, 4, dtype=f64), torch.ones(2, 4, dtype=torch.bool),
                        num_subcarriers=2)
    assert assign.tolist() == [0, 0, -1, -1]


def test_hop1_matching_batched_equals_unbatched():
    g = torch.Generator().manual_seed(0)
    score = torch.rand(7, 3, 9, generator=g).round(decimals=1)  # many ties
    eligible = torch.rand(7, 3, 9, generator=g) < 0.6
    batched = hop1_match(score, eligible, num_subcarriers=4)
    for b in range(7):
        assert torch.equal(batched[b], hop1_match(score[b], eligible[b], num_subcarriers=4))
        # walk-the-list reference implementation of SPEC §4
        pairs = sorted((-score[b, m, k].item(), m, k) for m in range(3) for k in range(9)
                       if eligible[b, m, k])
        want, taken = [-1] * 9, 0
        for _, m, k in pairs:
            if want[k] < 0 and taken < 4:
                want[k], taken = m, taken + 1
        assert batched[b].tolist() == want


def test_subcarrier_allocation_ranks_holders_only():
    score = _t([[0.1, 0.9], [0.5, 0.5], [0.9, 0.1]])
    holders = torch.tensor([True, True, False])
    alloc = allocate_subcarriers(score, holders, noma_users=1)
    assert alloc.tolist() == [[False, True], [True, False], [False, False]]
    alloc = allocate_subcarriers(score, holders, noma_users=2)
    assert alloc.tolist() == [[True, True], [True, True], [False, False]]


def test_power_split_and_equal_split():
    alloc = torch.tensor([[True, True, False], [True, True, False]])
    p = split_power(_t([1.0, 0.6]), _t([[0.25, 0.75, 1.0], [0.0, 0.0, 1.0]]), alloc)
    assert torch.allclose(p, _t([[0.25, 0.75, 0.0], [0.3, 0.3, 0.0]]))


def test_fifo_service_carry_over():
    # one server, three tasks in FIFO order 2, 0, 1; capacity 10
    remaining = _t([4.0, 8.0, 3.0])
    served = fifo_service(remaining, torch.tensor([0, 0, 0]), torch.tensor([1, 2, 0]),
                          _t([10.0, 10.0, 10.0]))
    assert served.tolist() == [4.0, 3.0, 3.0]
    # two servers do not share capacity
    served = fifo_service(remaining, torch.tensor([0, 1, -1]), torch.tensor([0, 1, 2]),
                          _t([1.0, 20.0, 5.0]))
    assert served.tolist() == [1.0, 8.0, 0.0]


def test_bs_cpu_shares():
    s = bs_cpu_shares(_t([0.2, 0.6, 1.0]), torch.tensor([True, True, False]))
    assert torch.allclose(s, _t([0.25, 0.75, 0.0]))
    s = bs_cpu_shares(_t([0.0, 0.0, 1.0]), torch.tensor([True, True, False]))
    assert torch.allclose(s, _t([0.5, 0.5, 0.0]))
    s = bs_cpu_shares(_t([0.0, 0.5, 1.0]), torch.tensor([True, True, False]))
    assert torch.allclose(s, _t([0.0, 1.0, 0.0]))
