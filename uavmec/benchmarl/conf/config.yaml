# python -m uavmec.benchmarl [algorithm=ALGO] [task=uavmec/SCENARIO] [task.<EnvConfig key>=…]
#   [seed=S] [experiment.<key>=…] [model.<key>=…] [eval.episodes=N]
# ALGO: a continuous-action BenchMARL algorithm: mappo (default), ippo, maddpg, iddpg, masac, isac.
# SCENARIO: paper (default), ofdma, relay_only: conf/env/<SCENARIO>.yaml, task.* keys override it.
# BenchMARL's own config groups (experiment, algorithm, model) come from its package.
defaults:
  - experiment: base_experiment
  - algorithm: mappo          # any continuous-action BenchMARL algorithm
  - task: uavmec/paper
  - model: layers/mlp
  - model@critic_model: layers/mlp
  - _self_

seed: 0
eval:                        # the project's evaluation (uavmec.benchmarl.AoIEvaluation)
  episodes: 16               # as `python -m uavmec.evaluate`
  seed_offset: 1000003       # env seed = seed + this, as uavmec.train / uavmec.evaluate
  baselines: [random, greedy]  # heuristics evaluated once on the same episodes ([] for none)

experiment:                  # BenchMARL's base_experiment, but for these
  loggers: [csv]             # wandb needs an account; add it with experiment.loggers=[csv,wandb]
  render: false              # the env draws nothing

hydra:
  searchpath:
    - pkg://benchmarl.conf
  run:
    dir: outputs/benchmarl/${hydra:runtime.choices.algorithm}-seed${seed}-${now:%Y%m%d-%H%M%S}
  sweep:
    dir: multirun/benchmarl/${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
