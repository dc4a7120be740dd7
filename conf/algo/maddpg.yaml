# MADDPG (SPEC §10, Lowe et al. 2017): a centralised critic per agent on its own reward. The
# options here are MADDPG's own; the learning options shared with FRL are the `learning`
# group's (conf/learning/, chosen by the profile: docs/configuration.md).
defaults:
  - maddpg_schema         # types (uavmec/training/config.py: MADDPGConfig)
  - _self_
name: maddpg
critic_lr: 1.0e-3
max_grad_norm: null       # null = no clipping
compile_update: false     # torch.compile both losses (forward + backward); slower than eager on a 2-core CPU (docs/notes/performance-history.md)
