# @package _global_
# Learning study (not a figure; uavmec/sweeps/study.py): what the fair comparison's choices
# cost on the TUNING seeds 20-22, default scenario, learning=cpu — FRL's local critics on/off,
# policy delay 1 or 2, common or independent initialisation; MADDPG with d = 1 or 2 (the FRL
# keys do not apply to it: its runs are shared); greedy on the same episodes.
#   python -m uavmec.sweep -m +experiment=study/fair_comparison
#   python -m uavmec.sweeps.study fair_comparison
# The 2026-12-22 numbers of docs/notes/learning-study.md ("The fair comparison") were measured
# by scripts before this file existed, with the same code and seeds.
experiment_name: study_fair_comparison
hydra:
  sweeper:
    params:
      algo: frl,maddpg,greedy
      learning.use_local_critics: true,false
      learning.policy_delay: 1,2
      learning.federation_init: common,independent
      seed: 20,21,22
