# Settings of `make reproduce-figures PROFILE=paper` (experiments/reproduce_figures.py reads
# conf/reproduce/<profile>.yaml when it exists; command-line options and overrides win).
# The paper profile's learning track is `paper` (SPEC §10 as written): fig. 8's prior variants
# are that track with the greedy prior.
experiments:
  fig8_policies_vs_k: ["learning=paper,paper_prior"]
