# MADDPG (SPEC §10, Lowe et al. 2017): a centralised critic per agent on its own reward.
name: maddpg
gamma: 0.99
critic_lr: 1.0e-3
actor_lr: 1.0e-4
policy_delay: 1
max_grad_norm: null
action_reg: 0.0          # λ·mean(atanh(a)²) added to the actor loss (Lowe et al. code use 1e-3); 0 = off
