# @package _global_
# Fig. 9 (the paper's question, SPEC §10 fair comparison): FRL against MADDPG on the
# default scenario, on seeds never used for tuning (100–104; the learning options were
# chosen on seeds 0–2 and 20–22), under both learning tracks with the same options for
# both algorithms: learning=cpu (the project's options) and learning=paper (SPEC §10 as
# written: plain MLP actors and critics), and both on the greedy prior (learning=cpu_prior,
# the prior computed from each agent's own observation). greedy, its observation-only twin greedy_obs and
# random are evaluated on the same episodes.
experiment_name: fig9_frl_vs_maddpg
hydra:
  sweeper:
    params:
      algo: frl,maddpg,random,greedy,greedy_obs
      learning: cpu,paper,cpu_prior
      seed: 100,101,102,103,104
