# @package learning
# `learning=cpu` with the actors as residuals on the greedy heuristic: the residual learns
# the hop-1 scores only, at actor lr 1e-3, with the score head that sees "this device is in
# my cell" and a critic that sees which UAV the matching gives each device to; the score
# residual is centred over the devices (a common shift only clips).
defaults:
  - cpu
  - _self_
name: cpu_prior
prior: greedy
learn: [score]
score_centring: true
actor_lr: 1.0e-3
score_head: cell
critic_arch: device_select
