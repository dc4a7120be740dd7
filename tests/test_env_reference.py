"""The 30-step reference trace of SPEC §14 (fixed layout, fixed sizes, no fading)."""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env


@pytest.mark.parametrize("batch,compile_slot",
                         [((), False), ((3,), False), ((3,), True), ((), True)],
                         ids=["eager-()", "eager-(3,)", "kernel-(3,)", "kernel-()"])
def test_reference_trace(reference_cases, batch, compile_slot, request):
    if compile_slot:
        request.getfixturevalue("needs_kernel")
    trace = reference_cases["trace"]
    env = make_env(batch_size=batch, seed=123, compile_slot=compile_slot, **trace["config"])
    td = env.reset()
    for t, step in enumerate(trace["steps"]):
        ua = torch.tensor(step["uav_action"], dtype=torch.float32)
        ba = torch.tensor(step["bs_action"], dtype=torch.float32).reshape(1, -1)
        td["uav", "action"] = ua.expand(*batch, *ua.shape).clone()
        td["bs", "action"] = ba.expand(*batch, *ba.shape).clone()
        out = env.step(td)["next"]
        info = out["info"]
        want = lambda key: torch.tensor(step[key]).expand(*batch, *torch.tensor(step[key]).shape)  # noqa: E731
        assert torch.equal(info["aoi_uav"], want("aoi_uav").float()), f"A^U at step {t}"
        assert torch.equal(info["aoi_bs"], want("aoi_bs").float()), f"A^B at step {t}"
        assert (info["uav_pos"] - want("uav_pos").float()).abs().max() < 0.01, f"pos at {t}"
        assert torch.equal(info["collisions"], want("collisions")), f"collisions at {t}"
        assert torch.allclose(out["uav", "reward"].squeeze(-1), want("reward_uav").float(),
                              atol=1e-5), f"UAV rewards at step {t}"
        assert torch.allclose(out["bs", "reward"].reshape(batch),
                              torch.full(batch, step["reward_bs"]), atol=1e-5)
        td = out
