# @package _global_
# Fig. 5 (SPEC §13): AoI vs the number of hop-2 subcarriers L, PD-NOMA (noma_users = 2)
# vs OFDMA (noma_users = 1); FRL (also on the greedy prior: fig. 6's runs) with random and
# greedy references and the lower bound.
# greedy and static (fixed policies) measure the model claims of docs/results.md without
# learning noise, on the same seeds and episodes as the learners.
experiment_name: fig5_noma_vs_ofdma
hydra:
  sweeper:
    params:
      algo: frl,random,greedy,static
      env.hop2_subcarriers: 1,2,3
      env.noma_users: 2,1
      learning: cpu,cpu_prior
      seed: 0,1,2
