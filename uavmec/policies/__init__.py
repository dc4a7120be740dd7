"""Heuristic policies (SPEC §11): random, greedy (max-age-first), static (k-means hover)."""

from uavmec.policies.heuristics import (HEURISTICS, GreedyPolicy, ObservedGreedyPolicy, RandomPolicy,
                                        StaticPolicy,
                                        kmeans_centres, make_heuristic, priority_to_action)

__all__ = ["HEURISTICS", "GreedyPolicy", "ObservedGreedyPolicy", "RandomPolicy", "StaticPolicy", "kmeans_centres",
           "make_heuristic", "priority_to_action"]
