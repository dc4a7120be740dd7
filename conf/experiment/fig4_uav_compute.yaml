# @package _global_
# Fig. 4 (SPEC §13): AoI vs K with UAV compute (MEC at the UAVs) and relay-only
# (`uav_compute: false`, the paper's "network without UAV"), FRL and MADDPG, with random
# and greedy as references and the lower bound of each mode; K up to 24, the paper's high
# load, so the learners' "UAV compute ≈ 28 % better at high load" is tested too (issue 25).
# Both learners also as residuals on the greedy prior (learning=cpu_prior, issue 26).
# greedy and static (fixed policies) measure the model claims of docs/results.md without
# learning noise, on the same seeds and episodes as the learners.
experiment_name: fig4_uav_compute
hydra:
  sweeper:
    params:
      algo: frl,maddpg,random,greedy,static
      env.num_devices: 9,15,18,24
      env.uav_compute: true,false
      learning: cpu,cpu_prior
      seed: 0,1,2
