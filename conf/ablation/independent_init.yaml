# @package _global_
# FRL's UAV actors initialised independently (no common start before federation).
learning:
  federation_init: independent
