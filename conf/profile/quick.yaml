# Small networks, many parallel envs, sized for one core of a 2-core CPU (run times: docs/training.md,
# "How long things take"). The budget and sizes only; the learning options are the
# `learning` group's (learning=cpu by default here).
defaults:
  - /learning@_global_.learning: cpu   # the learning options (conf/learning/); learning=… picks another
  - _self_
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
