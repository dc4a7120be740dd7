# @package _global_
# one actor update per critic update (twice the actor updates of d = 2).
learning:
  policy_delay: 1
