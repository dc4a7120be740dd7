# Settings of `make reproduce-figures PROFILE=smoke` (experiments/reproduce_figures.py reads
# conf/reproduce/<profile>.yaml when it exists; command-line options and overrides win).
# A few-minute end-to-end check of every sweep, figure and table path on real tiny runs
# (docs/experiments.md, "The smoke reproduction"): not results. Two seeds, so that every
# claim row of the results page gets an interval and a verdict; two values per axis.
outputs:                     # never the committed figures/ and docs/results.md
  results_dir: outputs/reproduce-smoke/results
  figures_dir: outputs/reproduce-smoke/figures
  docs: outputs/reproduce-smoke/results.md
overrides:                   # passed to every sweep
  - "seed=0,1"
  - profile.iterations=8     # 8 × 8 envs × 25 slots: two training episodes per env
  - profile.warmup_iters=2
  - profile.updates_per_iter=4
  - profile.eval_every=8
  - profile.checkpoint_every=4
  - profile.eval_episodes=4
experiments:                 # per experiment, replacing its axes (figs. 3–6: the profile's track only)
  fig3_aoi_vs_k: ["env.num_devices=9,18", "learning=paper"]
  fig4_uav_compute: ["env.num_devices=9,18", "learning=paper"]
  fig4b_high_load: ["env.num_devices=9,24"]
  fig5_noma_vs_ofdma: ["env.hop2_subcarriers=1,3", "learning=paper"]
  fig6_frl_vs_maddpg_l: ["env.hop2_subcarriers=1,3", "learning=paper"]
  fig11_frl_vs_maddpg_l_fresh: ["env.hop2_subcarriers=1,3"]
  fig8_policies_vs_k: ["env.num_devices=9,18", "learning=paper,paper_prior",
                       "algo=frl,maddpg,greedy,static,random,bm_mappo"]
  fig12_benchmarl_baselines: ["algo=frl,greedy,random,bm_mappo,bm_maddpg"]  # one batch each
