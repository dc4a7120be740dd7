# Small networks, many parallel envs, sized for one core of a 2-core CPU (see docs/learning.md
# for the measured learning curves that chose these values).
name: quick
net: {actor_hidden: [128, 128], local_critic_hidden: [128, 128], global_critic_hidden: [128, 128], activation: relu}
num_envs: 16
steps_per_iter: 25        # 400 frames per iteration
iterations: 150           # 60,000 frames = 600 episodes of 100 slots
warmup_iters: 2
updates_per_iter: 32
batch_size: 128
buffer_size: 100000
tau: 0.01
noise: {sigma_init: 0.3, sigma_end: 0.05}
eval_every: 25
eval_episodes: 16
checkpoint_every: 10
# SPEC §10b options for both algorithms (algo.<key>=… overrides one)
learning:
  gamma: 0.95
  n_step: 5
  reward_centering: true
  critic_layernorm: true
  target_update: critic
  critic_warmup: 500
  score_head: shared
  prefill_greedy: 10
  prefill_random: 5
