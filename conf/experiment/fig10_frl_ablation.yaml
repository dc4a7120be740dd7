# @package _global_
# Fig. 10 (SPEC §10's parts, not in the paper): FRL with one part removed at a time
# (conf/ablation/: the local critics, the twin global critics, federated averaging, the
# common initialisation, policy delay 2), on the default scenario, learning=cpu, on the fresh
# seeds of fig. 9 (100–104); greedy and random on the same episodes. The full FRL and the
# heuristics are fig. 9's runs (one record each).
experiment_name: fig10_frl_ablation
hydra:
  sweeper:
    params:
      algo: frl,greedy,random
      ablation: full,no_local_critics,one_global_critic,no_federation,independent_init,policy_delay_1
      seed: 100,101,102,103,104
