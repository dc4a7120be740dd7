# Small networks, many parallel envs: one run in about a minute on one core of a 2-core CPU,
# so that `make reproduce-figures` (~80 trainings) fits in ~45 min. Not enough to learn the
# UAV trajectories well: see docs/results.md for what it reaches (and `paper` for the real thing).
name: quick
net: {actor_hidden: [128, 128], local_critic_hidden: [128, 128], global_critic_hidden: [128, 128], activation: relu}
num_envs: 16
steps_per_iter: 25        # 400 frames per iteration
iterations: 100           # 40,000 frames = 400 episodes of 100 slots
warmup_iters: 4
updates_per_iter: 8
batch_size: 128
buffer_size: 100000
tau: 0.005
noise: {sigma_init: 0.3, sigma_end: 0.05}
eval_every: 25
eval_episodes: 16
checkpoint_every: 10
