# The paper's hyper-parameters (SPEC §10): 500 episodes × 100 slots, one env.
defaults:
  - /learning@_global_.learning: paper   # the learning options (conf/learning/); learning=… picks another
  - _self_
name: paper
net: {actor_hidden: [2048, 1024, 512], local_critic_hidden: [1024, 512], global_critic_hidden: [2048, 1024], activation: relu}
num_envs: 1
steps_per_iter: 100
iterations: 500
warmup_iters: 5
updates_per_iter: 100
batch_size: 64
buffer_size: 500000
tau: 5.0e-4
noise: {sigma_init: 0.3, sigma_end: 0.05}
eval_every: 50
eval_episodes: 16
checkpoint_every: 10
