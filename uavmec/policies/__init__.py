"""Heuristic policies (SPEC §11): random, greedy (max-age-first), static (k-means hover),
greedy's observation-only twin; :func:`register_heuristic` adds one."""

from uavmec.policies.heuristics import (HEURISTICS, GreedyPolicy, HeuristicPolicy,
                                        ObservedGreedyPolicy, RandomPolicy, StaticPolicy,
                                        kmeans_centres, make_heuristic, priority_to_action,
                                        register_heuristic)

__all__ = ["HEURISTICS", "GreedyPolicy", "HeuristicPolicy", "ObservedGreedyPolicy",
           "RandomPolicy", "StaticPolicy", "kmeans_centres", "make_heuristic",
           "priority_to_action", "register_heuristic"]
