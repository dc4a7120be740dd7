# Seconds-long end-to-end check (tests); not for results.
defaults:
  - /learning@_global_.learning: paper   # the learning options (conf/learning/); learning=… picks another
  - _self_
name: smoke
net: {actor_hidden: [32, 32], local_critic_hidden: [32, 32], global_critic_hidden: [32, 32], activation: relu}
num_envs: 8
steps_per_iter: 25        # env steps per collection; frames per iteration = num_envs × steps_per_iter
iterations: 24
warmup_iters: 2           # iterations collected before the first update
updates_per_iter: 8
batch_size: 64
buffer_size: 20000
tau: 0.01
noise: {sigma_init: 0.3, sigma_end: 0.05}
eval_every: 12
eval_episodes: 8
checkpoint_every: 6
