# @package _global_
# Fig. 6 (SPEC §13): BS AoI vs L, FRL vs MADDPG, under PD-NOMA (a) and OFDMA (b), with
# random and greedy references and the lower bound. The FRL runs are those of fig. 5; both
# learners also as residuals on the greedy prior (learning=cpu_prior, issue 26).
# greedy and static (fixed policies) measure the model claims of docs/results.md without
# learning noise, on the same seeds and episodes as the learners.
experiment_name: fig6_frl_vs_maddpg_l
hydra:
  sweeper:
    params:
      algo: frl,maddpg,random,greedy,static
      env.hop2_subcarriers: 1,2,3
      learning: cpu,cpu_prior
      env.noma_users: 2,1
      seed: 0,1,2
