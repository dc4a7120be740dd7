"""Analysis: the BS-AoI lower bound, the communication overhead table, statistics
over seeds and the run-record schema (see each module's docstring)."""

from __future__ import annotations

from uavmec.analysis.lower_bound import (LowerBound, StageBound, finite_horizon_bound_bs_aoi,
                                         finite_schedule_minimum, lower_bound,
                                         lower_bound_bs_aoi, sawtooth_bound)
from uavmec.analysis.overhead import mlp_param_count, overhead_bits, overhead_markdown
from uavmec.analysis.results import (ALGOS, Claim, Curve, Paired, RunRecord, Trend,
                                     aggregate_curves, env_diff, filter_records,
                                     headline_claims, load_records, make_record,
                                     paired_improvement, reward_curves, save_record, trend)
from uavmec.analysis.stats import (Effect, Group, MeanCI, compare, group_by, mean_ci, normal_ppf,
                                   student_t_cdf, student_t_ppf, verdict)

__all__ = [
    "ALGOS", "Claim", "Curve", "Effect", "Group", "LowerBound", "MeanCI", "Paired", "RunRecord",
    "StageBound", "Trend", "aggregate_curves", "compare", "env_diff", "filter_records",
    "finite_horizon_bound_bs_aoi", "finite_schedule_minimum", "group_by", "headline_claims",
    "load_records", "lower_bound", "lower_bound_bs_aoi", "make_record", "mean_ci",
    "mlp_param_count", "normal_ppf", "overhead_bits", "overhead_markdown", "paired_improvement",
    "reward_curves", "save_record", "sawtooth_bound", "student_t_cdf", "student_t_ppf", "trend",
    "verdict",
]
