# FRL (SPEC §10): twin global critics + local critics + federated UAV actors. The options
# here are FRL's own; the learning options shared with MADDPG are the `learning` group's
# (conf/learning/, chosen by the profile: docs/configuration.md).
defaults:
  - frl_schema            # types (uavmec/training/config.py: FRLConfig)
  - _self_
name: frl
critic_lr: 1.0e-3
federation_every: 10      # E_f actor updates per aggregation round; null = never
federation_weight: 0.5    # w = Ω_mm; 1 = no federation, 1/M = full averaging
policy_noise: 0.2         # target policy smoothing std
noise_clip: 0.5
twin_global: true         # ablation: false = a single global critic
max_grad_norm: null       # null = no clipping
compile_update: false     # torch.compile both losses (forward + backward); slower than eager on a 2-core CPU (docs/notes/performance-history.md)
