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
use_local_critics: false  # FRL only: off in this track (its local critics' move gradient pointed the wrong way)
federation_init: independent  # FRL only
# The fair comparison of SPEC §10 (FRL with its local critics and one common initialisation,
# the same policy delay for both algorithms) is the branch `fair-comparison`; it becomes
# this track when its reproduction's records are committed (docs/notes/learning-study.md).
