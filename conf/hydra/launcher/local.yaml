# The default launcher of conf/sweep.yaml: Hydra's joblib launcher, jobs in parallel
# processes on this machine. `hydra.launcher.n_jobs=N` changes the parallelism (keep
# n_jobs × `threads` ≈ the number of cores). Selected as a file rather than by setting
# hydra.launcher.n_jobs in sweep.yaml so that `hydra/launcher=slurm` can replace it.
defaults:
  - joblib

n_jobs: 2
