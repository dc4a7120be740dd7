# @package _global_
# FRL without its local critics Q_i(o_i, a_i): the actors learn through the global critics only.
learning:
  use_local_critics: false
