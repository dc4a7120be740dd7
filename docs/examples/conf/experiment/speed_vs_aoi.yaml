# @package _global_
# The sweep of the guide docs/guides/add-a-figure.md: BS AoI against the UAVs' largest
# move per slot D (env.max_step_m) on the default scenario, for the fixed policies
# (heuristic evaluations only: seconds per job). Drawn by docs/examples/speed_figure.py.
experiment_name: speed_vs_aoi
hydra:
  sweeper:
    params:
      algo: greedy,static,random
      env.max_step_m: 0.5,1.0,2.0,4.0
      seed: 0,1,2
