# The sweep task app: `python -m uavmec.sweep -m +experiment=<name> [profile=quick|paper]`.
# One job = one (algo, env, profile, seed); its result is cached under
# ${results_dir}/records/<key>.json, the key a hash of the resolved algo, env, profile
# and seed (see docs/experiments.md). Jobs run in parallel with Hydra's joblib launcher.
defaults:
  - env: paper
  - algo: frl              # frl | maddpg (trained) | random | greedy | static (evaluated only)
  - profile: quick
  - ablation: full          # FRL's named ablations (conf/ablation/): full = none removed
  - logger: none
  - override hydra/launcher: local   # joblib, n_jobs 2 (conf/hydra/launcher/local.yaml); hydra/launcher=slurm for SLURM
  - _self_

seed: 0
device: cpu
eval_seed_offset: 1000003  # evaluation envs use seed + this, as in `uavmec.train`
results_dir: results       # relative paths are relative to the repository root
experiment_name: adhoc     # set by each conf/experiment/*.yaml; names the index of its runs
threads: 1                 # torch threads per job (n_jobs × threads ≈ cores)
imports: []                # Python modules or .py files to import first (an algorithm defined outside the framework)
keep_checkpoints: false    # keep runs/<key>/checkpoints/last.pt after the record is written

hydra:
  sweep:
    dir: ${uavmec.path:${results_dir}}/sweeps/${experiment_name}/${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.num}
  run:
    dir: ${uavmec.path:${results_dir}}/sweeps/single/${now:%Y%m%d-%H%M%S}
  job:
    chdir: false
