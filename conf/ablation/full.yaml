# @package _global_
# FRL as SPEC §10 defines it: no part removed (the ablations: conf/ablation/, docs/experiments.md).
