defaults:
  - env: paper
  - algo: frl
  - profile: quick
  - logger: csv
  - _self_

seed: 0
device: cpu
resume: false                 # continue from ${run_dir}/checkpoints/last.pt
run_dir: outputs/train/${algo.name}-${profile.name}-seed${seed}
eval_seed_offset: 1000003     # evaluation envs use seed + this: never a training seed
baselines: true               # also evaluate random and greedy on the same seeds at the end
progress: true                # tqdm bar
threads: 1                    # torch CPU threads; small nets gain little from more, and lose a lot when cores are shared

hydra:
  run:
    dir: ${run_dir}
  sweep:
    dir: multirun/train/${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
