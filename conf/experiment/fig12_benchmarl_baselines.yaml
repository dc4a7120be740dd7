# @package _global_
# Fig. 12 (issue 27, not in the paper): BenchMARL's stock algorithms as baselines — MAPPO, IPPO,
# MADDPG and MASAC with BenchMARL's defaults and 2×128 MLPs (uavmec.benchmarl.baseline), at the
# profile's frame budget (20,000 frames at profile=quick) and at 5× it — beside the project's
# FRL and MADDPG (fig. 1's runs), greedy and random, on the default scenario and the same
# evaluation episodes, seeds 0–2 (nobody tuned BenchMARL's algorithms here). Its bm_* jobs
# need the `benchmarl` extra: experiments/reproduce_figures.py runs this sweep with
# .venv-benchmarl/bin/python (make setup-benchmarl).
experiment_name: fig12_benchmarl_baselines
hydra:
  sweeper:
    params:
      algo: frl,maddpg,greedy,random,bm_mappo,bm_ippo,bm_maddpg,bm_masac,bm_mappo_5x,bm_ippo_5x,bm_maddpg_5x,bm_masac_5x
      seed: 0,1,2
