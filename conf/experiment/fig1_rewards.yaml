# @package _global_
# Fig. 1 (SPEC §13): return per training episode, FRL vs MADDPG, on the default scenario
# (K = 15, M = 5, F = 4, L = 3, PD-NOMA, UAV compute). random and greedy are evaluated on
# the same evaluation seeds and drawn as reference levels.
#   python -m uavmec.sweep -m +experiment=fig1_rewards [profile=quick|paper]
experiment_name: fig1_rewards
hydra:
  sweeper:
    params:
      algo: frl,maddpg,random,greedy
      seed: 0,1,2
