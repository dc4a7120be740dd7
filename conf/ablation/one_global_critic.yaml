# @package _global_
# FRL with one global critic instead of the twin pair (no min over two, no target smoothing gain).
algo:
  twin_global: false
