# @package learning
# `learning=paper` with the actors as residuals on the greedy heuristic (fig. 8's prior
# variants at profile=paper and profile=smoke); nothing else changed.
defaults:
  - paper
  - _self_
name: paper_prior
prior: greedy
