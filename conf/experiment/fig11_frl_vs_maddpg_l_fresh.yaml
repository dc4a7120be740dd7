# @package _global_
# Fig. 11 (the paper's question across a sweep, SPEC §10 fair comparison): fig. 6's L sweep
# (BS AoI vs L, PD-NOMA and OFDMA), FRL against MADDPG under learning=cpu and under
# learning=paper (SPEC §10 as written), on the fresh
# seeds of fig. 9 (100–104, never used for tuning); greedy and random on the same
# episodes. The default point (L = 3, PD-NOMA) is fig. 9's runs (one record each).
experiment_name: fig11_frl_vs_maddpg_l_fresh
hydra:
  sweeper:
    params:
      algo: frl,maddpg,random,greedy
      env.hop2_subcarriers: 1,2,3
      env.noma_users: 2,1
      learning: cpu,paper
      seed: 100,101,102,103,104
