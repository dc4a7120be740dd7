defaults:
  - env: paper
  - algo: frl
  - profile: quick
  - ablation: full          # FRL's named ablations (conf/ablation/): full = none removed
  - logger: csv
  - override hydra/job_logging: none   # no train.log: Hydra writes no file (see hydra.run below)
  - _self_

seed: 0
device: cpu
resume: false                 # continue from <run_dir>/checkpoints/last.pt (same resolved config only)
run_dir: null                 # null: outputs/train/<algo>-<profile>-seed<S>-<8 hex of the resolved config> (docs/training.md)
eval_seed_offset: 1000003     # evaluation envs use seed + this: never a training seed
baselines: true               # also evaluate random and greedy on the same seeds at the end
progress: true                # tqdm bar
threads: 1                    # torch CPU threads; small nets gain little from more, and lose a lot when cores are shared
imports: []                   # Python modules or .py files to import first: an algorithm defined outside the framework registers itself (docs/guides/add-an-algorithm.md)

hydra:
  run:
    dir: .                    # the program creates run_dir itself, once every value is checked
  output_subdir: null         # it also writes <run_dir>/.hydra/config.yaml and overrides.yaml
  sweep:
    dir: multirun/train/${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
