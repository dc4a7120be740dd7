# @package _global_
# FRL without federated averaging: w = 1 keeps each UAV actor's own weights every round.
algo:
  federation_weight: 1.0
