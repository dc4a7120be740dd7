# FRL (SPEC §10): twin global critics + local critics + federated UAV actors.
name: frl
gamma: null               # discount per slot; null = profile.learning.gamma (0.99 if unset)
critic_lr: 1.0e-3
actor_lr: null            # null = the profile's (profile.learning / prior_learning), else 1e-4
policy_delay: 2           # d: critic updates per actor update
federation_every: 10      # E_f actor updates per aggregation round; null = never
federation_weight: 0.5    # w = Ω_mm; 1 = no federation, 1/M = full averaging
federation_init: null     # independent | common (every UAV actor starts from one init, as FedAvg); null = the profile's, else independent
policy_noise: 0.2         # target policy smoothing std
noise_clip: 0.5
use_local_critics: null   # ablation: false = global term only; null = the profile's choice, else true (SPEC §10)
twin_global: true         # ablation: false = a single global critic
max_grad_norm: null
compile_update: false     # torch.compile both losses (forward + backward); slower than eager on a 2-core CPU (docs/notes/performance-history.md)
action_reg: null         # λ·mean(atanh(a)²) added to the actor loss (Lowe et al. code use 1e-3); 0 = off
# SPEC §10b learning options, the same keys for both algorithms. null = the profile's
# choice (profile.learning.<key>), or the paper's setting (off) where the profile names none.
uav_reward: null          # the UAV agents' training reward: voronoi | team; null = the profile's, else env.uav_reward
n_step: null              # n-step returns (TorchRL MultiStepTransform); 1 = TD(0)
reward_centering: null    # subtract a running mean reward from the TD targets
critic_layernorm: null    # LayerNorm after every hidden layer of every critic
critic_move_features: null  # critics also see distances/coverage after this slot's move (differentiable in the move)
critic_arch: null         # mlp | device (decomposed over devices: one shared per-device value head) | device_select (+ soft hop-1 selection features)
critic_afterstate: null   # critics see the state after the move's deterministic part (afterstate), moves zeroed
target_update: null       # actor (soft-update targets after each actor step) | critic (after each critic step)
critic_warmup: null       # critic updates before the first actor update
score_head: null          # mlp (K score outputs) | shared (one per-device head, permutation-equivariant) | cell (shared + "in my Voronoi cell" feature)
move_head: null           # mlp | attend | cell (with score_head=shared|cell: move toward a learned soft choice of devices, all or own cell)
prior: null               # none | greedy | static: residual policy on that heuristic
prior_scale: null         # β: the residual's range, a = clip(a_prior + β·tanh(f(o)), ±1)
learn: null               # all, or a list of move, score, power, weight, cpu, bs_score, bs_cpu (with a prior)
score_centring: null      # with a prior: centre the score residual over the K devices (a common shift only clips)
prefill_greedy: null      # iterations of greedy (+ noise) episodes put in the replay before training
prefill_random: null      # iterations of random episodes put in the replay before training
shaping: null             # none | coverage: potential-based shaping F = γΦ(s')−Φ(s) of every training reward (Φ = −κ·mean distance to the nearest UAV)
shaping_scale: null       # κ of the coverage potential (reward units per coverage radius)
