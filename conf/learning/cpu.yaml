# @package learning
# The project's learning options for a 2-core CPU budget, the same for both algorithms
# (docs/algorithms.md, "What each option is worth"; the measurements: docs/notes/learning-study.md).
# `learning=cpu`; the default of profile=quick. Keys not named here are learning=paper's.
defaults:
  - paper
  - _self_
name: cpu
uav_reward: team          # the UAV agents learn from the all-device UAV-tier age (Voronoi rewards shedding)
gamma: 0.95
n_step: 5
reward_centering: true
critic_layernorm: true    # MLP critics only (FRL's BS local critic, when local critics are on)
target_update: critic
critic_warmup: 500
score_head: shared
move_head: cell           # the move attends over the UAV's own Voronoi cell
critic_arch: device
prefill_greedy: 10
prefill_random: 5
# FRL runs as SPEC §10 defines it here too: local critics on, federated UAV actors from one
# common initialisation, policy delay 2 for both algorithms (learning=paper's values).
