# @package _global_
# Fig. 3 (SPEC §13): mean AoI at the UAVs (a) and at the BS (b) vs the number of devices K,
# one curve per number of hop-1 subcarriers F; FRL (also on the greedy prior,
# learning=cpu_prior: issue 26) with random and greedy as references
# and the analytic lower bound (computed from each record's config, no job).
# greedy and static (fixed policies) measure the model claims of docs/results.md without
# learning noise, on the same seeds and episodes as the learners.
experiment_name: fig3_aoi_vs_k
hydra:
  sweeper:
    params:
      algo: frl,random,greedy,static
      env.num_devices: 9,15,18
      learning: cpu,cpu_prior
      env.hop1_subcarriers: 2,4
      seed: 0,1,2
