# python -m uavmec.evaluate policy=random|greedy|static|checkpoint [checkpoint=RUN_DIR] …
# Episodes: env seed = seed + eval_seed_offset, the same episodes a training run of that
# seed is evaluated on (its final evaluation and its random/greedy baselines).
defaults:
  - env: paper
  - override hydra/job_logging: none   # Hydra writes no file (see hydra.run below)
  - _self_

policy: greedy     # random | greedy | static | checkpoint (a trained run: needs checkpoint=…)
checkpoint: null   # policy=checkpoint: a run directory or its checkpoints/last.pt
seed: null         # null: 0 for a heuristic, the run's own seed for policy=checkpoint
eval_seed_offset: 1000003   # as in `uavmec.train`: env seed = seed + this (0: seed is the env seed)
imports: []        # Python modules or .py files to import first (a checkpoint of an algorithm defined outside the framework)
device: cpu
out_dir: null      # null: a new outputs/evaluate/<policy>-seed<S>-<time> per command
eval:
  episodes: null   # null: 16 for a heuristic, the run's profile.eval_episodes for policy=checkpoint

hydra:
  run:
    dir: .         # the program creates out_dir itself, once every value is checked
  output_subdir: null
  sweep:
    dir: multirun/evaluate/${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
