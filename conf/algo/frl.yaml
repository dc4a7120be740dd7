# FRL (SPEC §10): twin global critics + local critics + federated UAV actors.
name: frl
gamma: 0.99
critic_lr: 1.0e-3
actor_lr: 1.0e-4
policy_delay: 2           # d: critic updates per actor update
federation_every: 10      # E_f actor updates per aggregation round; null = never
federation_weight: 0.5    # w = Ω_mm; 1 = no federation, 1/M = full averaging
policy_noise: 0.2         # target policy smoothing std
noise_clip: 0.5
use_local_critics: true   # ablation: false = global term only
twin_global: true         # ablation: false = a single global critic
max_grad_norm: null
action_reg: 0.0          # λ·mean(atanh(a)²) added to the actor loss (Lowe et al. code use 1e-3); 0 = off
