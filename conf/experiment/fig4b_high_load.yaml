# @package _global_
# Fig. 4b (SPEC §13): fig. 4's model claim up to high load — AoI vs K with UAV compute and
# relay-only, K from 9 to 30 (fig. 4's 9, 15, 18, then 24 and 30), so that the paper's "UAV compute ≈ 28 % better
# at high load" (K ≥ 24) and "relay-only better below ≈ 16 devices" (the crossing) are
# tested with their magnitudes. The fixed policies greedy and static measure the model
# without learning noise (the learned curves of fig. 4 stop at K = 18: docs/results.md).
experiment_name: fig4b_high_load
hydra:
  sweeper:
    params:
      algo: random,greedy,static
      env.num_devices: 9,15,18,24,30
      env.uav_compute: true,false
      seed: 0,1,2
