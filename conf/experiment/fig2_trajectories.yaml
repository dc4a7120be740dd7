# @package _global_
# Fig. 2 (SPEC §13): UAV trajectories of FRL for K = 9 and K = 18 devices (devices, BS,
# coverage circles) — the trajectory of the final evaluation's first episode. These runs
# are also points of fig3_aoi_vs_k (F = 4), so they are computed once.
experiment_name: fig2_trajectories
hydra:
  sweeper:
    params:
      algo: frl
      env.num_devices: 9,18
      seed: 0,1,2
