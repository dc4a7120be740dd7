"""Does a trained critic know which way to fly?  ``python experiments/critic_move_gradient.py RUN``

Loads ``outputs/learning/RUN`` (metrics.json + checkpoints/last.pt), plays 32
greedy episodes (slots 20–60), and reports the mean cosine between the critic's
action gradient ∂Q/∂a_move of each UAV and greedy's move (where greedy moves):
≈ 0 means the actor gets no usable direction from the critic; > 0 that the
critic's gradient agrees with "fly toward the stalest device of my cell".
Also the correlation of ∂Q/∂score with greedy's scores (max-age-first).
"""
import json
import sys

import torch
torch.set_num_threads(1)
from uavmec.checkpoints import load_checkpoint, restore_learner
from uavmec.policies import make_heuristic
from uavmec.objectives.common import flat_joint_action
import uavmec
run = sys.argv[1]
ck, run_cfg, _ = load_checkpoint(f"outputs/learning/{run}")
learner, cfg = restore_learner(run_cfg, ck["learner"])
name = run_cfg["algo"]["name"]
loss = learner.loss
env = uavmec.make_env(batch_size=(32,), seed=5)
with torch.no_grad():
    td = env.rollout(60, make_heuristic("greedy", cfg), break_when_any_done=False)
td = td[:, 20:].reshape(-1)
state = td["state"]; ua = td["uav", "action"].clone().requires_grad_(True); ba = td["bs", "action"]
joint = flat_joint_action(ua, ba)
if name == "frl":
    q = loss.global_q(loss.global_critic_params[0], state, joint)
else:
    q = loss.central_q("bs", loss.bs_critic_params, state, joint.unsqueeze(-2))
q.sum().backward()
g = ua.grad[..., :2]                       # dQ/dmove [N, M, 2]
mv = td["uav", "action"][..., :2]          # greedy move
active = mv.norm(dim=-1) > 0.5
cos = torch.nn.functional.cosine_similarity(g, mv, dim=-1)
print(run, "global/central BS critic: mean cos(dQ/dmove, greedy move) =", float(cos[active].mean()), "n", int(active.sum()), "|g|", float(g.norm(dim=-1).mean()))
if name == "frl" and loss.use_local_critics:
    ua2 = td["uav", "action"].clone().requires_grad_(True)
    ql = loss.local_q("uav", loss.uav_local_critic_params, td["uav", "observation"], ua2)
    ql.sum().backward(); g2 = ua2.grad[..., :2]
    cos2 = torch.nn.functional.cosine_similarity(g2, mv, dim=-1)
    print("  local critic: mean cos =", float(cos2[active].mean()), "|g|", float(g2.norm(dim=-1).mean()))
g3 = ua.grad[..., 2:2 + cfg.num_devices]
sc = td["uav", "action"][..., 2:2 + cfg.num_devices]
print("  dQ/dscore corr with greedy score:", float(torch.corrcoef(torch.stack([g3.flatten(), sc.flatten()]))[0, 1]))
