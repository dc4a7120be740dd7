# Small networks, many parallel envs: the qualitative results on a 2-core CPU in minutes.
name: quick
net: {actor_hidden: [256, 256], local_critic_hidden: [256, 256], global_critic_hidden: [256, 256], activation: relu}
num_envs: 32
steps_per_iter: 25
iterations: 240
warmup_iters: 4
updates_per_iter: 16
batch_size: 256
buffer_size: 200000
tau: 0.005
noise: {sigma_init: 0.3, sigma_end: 0.05}
eval_every: 60
eval_episodes: 16
checkpoint_every: 20
