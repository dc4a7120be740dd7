# Settings of `make reproduce-figures PROFILE=paper` (experiments/reproduce_figures.py reads
# conf/reproduce/<profile>.yaml when it exists; command-line options and overrides win).
# The paper profile's learning track is `paper` (SPEC §10 as written): the prior variants of
# figs. 3–6 and 8 are that track with the greedy prior.
experiments:
  fig3_aoi_vs_k: ["learning=paper,paper_prior"]
  fig4_uav_compute: ["learning=paper,paper_prior"]
  fig5_noma_vs_ofdma: ["learning=paper,paper_prior"]
  fig6_frl_vs_maddpg_l: ["learning=paper,paper_prior"]
  fig8_policies_vs_k: ["learning=paper,paper_prior"]
