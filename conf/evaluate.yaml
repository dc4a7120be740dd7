defaults:
  - env: paper
  - _self_

policy: greedy     # random | greedy | static
seed: 0
device: cpu
eval:
  episodes: 16

hydra:
  run:
    dir: outputs/evaluate/${policy}/seed${seed}_${now:%Y%m%d-%H%M%S}
  sweep:
    dir: multirun/evaluate/${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
