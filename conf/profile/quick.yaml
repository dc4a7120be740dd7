# Small networks, many parallel envs, sized for one core of a 2-core CPU (run times: docs/training.md,
# "How long things take"). The `learning` block was chosen from the measured learning
# curves in docs/notes/learning-study.md; every key there is also an `algo.<key>=…` override.
name: quick
net: {actor_hidden: [128, 128], local_critic_hidden: [128, 128], global_critic_hidden: [128, 128], activation: relu}
num_envs: 16
steps_per_iter: 25        # 400 frames per iteration
iterations: 50            # 20,000 frames = 200 episodes of 100 slots (150 measured no better: docs/notes/learning-study.md)
warmup_iters: 2
updates_per_iter: 16      # 800 critic updates
batch_size: 128
buffer_size: 100000
tau: 0.01
noise: {sigma_init: 0.3, sigma_end: 0.05}
eval_every: 25
eval_episodes: 16
checkpoint_every: 10
# SPEC §10b options, the same for both algorithms (docs/notes/learning-study.md measures each)
learning:
  uav_reward: team          # the UAV agents learn from the all-device UAV-tier age (Voronoi rewards shedding)
  gamma: 0.95
  n_step: 5
  reward_centering: true
  critic_layernorm: true    # MLP critics only (FRL's BS local critic, when local critics are on)
  target_update: critic
  critic_warmup: 500
  score_head: shared
  move_head: cell           # the move attends over the UAV's own Voronoi cell (docs/notes/learning-study.md: moves were the whole gap)
  critic_arch: device
  prefill_greedy: 10
  prefill_random: 5
  use_local_critics: false  # FRL only: its local critics' move gradient points the wrong way (docs/notes/learning-study.md)
# with a heuristic prior (algo.prior=greedy), these replace the keys above (docs/notes/learning-study.md,
# "The second lever"): the residual learns the hop-1 scores only, at actor lr 1e-3, with the score
# head that sees "this device is in my cell" and a critic that sees which UAV the matching gives
# each device to; the score residual is centred over the devices (a common shift only clips).
# Explicit algo.<key> overrides still win.
prior_learning:
  learn: [score]
  score_centring: true
  actor_lr: 1.0e-3
  score_head: cell
  critic_arch: device_select
