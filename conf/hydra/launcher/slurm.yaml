# SLURM via submitit (pip install -e ".[cluster]"): one SLURM job per sweep job, as an array.
#   python -m uavmec.sweep -m +experiment=fig3_aoi_vs_k profile=paper hydra/launcher=slurm \
#       hydra.launcher.partition=cpu hydra.launcher.timeout_min=720
# Results land in the same cache (results/records/<key>.json) as local runs, so local and
# cluster sweeps can be mixed; put results_dir on a shared filesystem.
# Jobs whose record exists are answered without a SLURM job, so re-running a finished
# sweep submits nothing; the jobs import the uavmec of this clone (PYTHONPATH, see
# uavmec/sweeps/cluster.py). Tested on a local one-node cluster: tests/test_cluster.py.
defaults:
  - submitit_slurm

_target_: hydra_plugins.uavmec_slurm_launcher.cached_slurm.CachedSlurmLauncher
partition: null            # SLURM partition (sbatch --partition); null = the cluster default
account: null              # sbatch --account, if your cluster needs one
qos: null
timeout_min: 240           # wall-clock limit per job, minutes (paper profile: see docs/experiments.md)
cpus_per_task: 4           # set `threads` (torch threads per job) to the same number
gpus_per_node: null        # e.g. 1 together with device=cuda
mem_gb: 16
nodes: 1
tasks_per_node: 1
array_parallelism: 64      # most jobs running at once
# A job killed at its time limit is requeued (submitit checkpointing) up to this many
# times; it resumes from runs/<key>/checkpoints/last.pt, so nothing is lost.
max_num_timeout: 3
signal_delay_s: 120
setup: null                # shell lines run before the job, e.g. ["source /shared/uavmec/.venv/bin/activate"]
additional_parameters: {}  # any other sbatch option, e.g. {mail-type: END}
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
