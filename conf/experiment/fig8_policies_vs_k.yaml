# @package _global_
# Fig. 8 (not in the paper): BS AoI vs the number of devices K for every policy on one axis —
# FRL and MADDPG from scratch, both as residuals on the greedy prior (`frl_prior`,
# `maddpg_prior`: `algo.prior=greedy`, the same options otherwise), greedy, static, random
# and the lower bound. The from-scratch and heuristic runs are those of figs. 3 and 4.
experiment_name: fig8_policies_vs_k
hydra:
  sweeper:
    params:
      algo: frl,frl_prior,maddpg,maddpg_prior,greedy,static,random
      env.num_devices: 9,15,18
      seed: 0,1,2
