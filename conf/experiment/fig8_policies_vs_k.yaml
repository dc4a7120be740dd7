# @package _global_
# Fig. 8 (not in the paper): BS AoI vs the number of devices K for every policy on one axis —
# FRL and MADDPG from scratch (learning=cpu) and as residuals on the greedy prior
# (learning=cpu_prior), greedy, static, random, BenchMARL's MAPPO, IPPO, MADDPG and MASAC at
# the profile's frames (fig. 12's at K = 15) and the lower bound. The from-scratch and
# heuristic runs are those of figs. 3 and 4 (a heuristic or a baseline ignores `learning`:
# its two jobs per point are one run). Other profiles name their tracks in
# conf/reproduce/<profile>.yaml. The bm_* jobs need the `benchmarl` extra (fig. 12's note).
experiment_name: fig8_policies_vs_k
hydra:
  sweeper:
    params:
      algo: frl,maddpg,greedy,static,random,bm_mappo,bm_ippo,bm_maddpg,bm_masac
      learning: cpu,cpu_prior
      env.num_devices: 9,15,18
      seed: 0,1,2
