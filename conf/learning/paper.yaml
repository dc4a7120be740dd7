# @package learning
# The learning options of SPEC §10 as written, for both algorithms: every §10b option off.
# `learning=paper`; the default of profile=paper and profile=smoke. Every key is here with
# its value (docs/configuration.md, "Learning options"); `learning.<key>=…` overrides one.
defaults:
  - schema                # types (uavmec/training/config.py: LearningConfig)
  - _self_
name: paper
uav_reward: env           # the UAV agents' training reward: env (as env.uav_reward says) | voronoi | team
gamma: 0.99               # discount per slot
actor_lr: 1.0e-4
action_reg: 0.0           # λ·mean(atanh(a)²) added to the actor loss; 0 = off
n_step: 1                 # n-step returns (TorchRL MultiStepTransform); 1 = TD(0)
reward_centering: false   # subtract a running mean reward from the TD targets
critic_layernorm: false   # LayerNorm after every hidden layer of every MLP critic
critic_move_features: false  # critics also see distances/coverage after this slot's move
critic_arch: mlp          # mlp | device (one shared per-device value head) | device_select (+ soft hop-1 selection features)
critic_afterstate: false  # critics see the state after the move's deterministic part
target_update: actor      # actor (soft-update targets after each actor step) | critic (after each critic step)
critic_warmup: 0          # critic updates before the first actor update
policy_delay: 2           # d: critic updates per actor update (SPEC §10), the same for both algorithms
score_head: mlp           # mlp (K score outputs) | shared (one per-device head) | cell (shared + "in my Voronoi cell")
move_head: mlp            # mlp | attend | cell (with score_head=shared|cell: move toward a learned soft choice of devices)
bs_head: mlp              # mlp | shared (the BS scores and CPU weights from one head per UAV on its own features)
prior: none               # none | greedy | static: the actors are residuals on that heuristic
prior_scale: 0.5          # β: the residual's range, a = clip(a_prior + β·tanh(f(o)), ±1)
learn: all                # all, or a list of move, score, power, weight, cpu, bs_score, bs_cpu (with a prior)
score_centring: false     # with a prior: centre the score residual over the K devices
prefill_greedy: 0         # iterations of greedy (+ noise) episodes put in the replay before training
prefill_random: 0         # iterations of random episodes put in the replay before training
shaping: none             # none | coverage: potential-based shaping of every training reward (a transform of the training env)
shaping_scale: 1.0        # κ of the coverage potential (reward units per coverage radius)
validation_every: 0       # model selection: every N iterations play validation episodes (their own seed stream, never the evaluation's) and keep the best actors; 0 = off (the last actors)
validation_episodes: 8    # episodes of each validation
use_local_critics: true   # FRL only: the local critics Q_i(o_i, a_i) of SPEC §10
federation_init: common   # FRL only: common (every UAV actor starts from one init, FedAvg's broadcast; SPEC §10) | independent
