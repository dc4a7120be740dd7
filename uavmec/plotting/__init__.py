"""Figures and tables of SPEC §13 from stored run records (Agg canvas, no display)."""

from __future__ import annotations

from uavmec.plotting.figures import (fig1_rewards, fig2_trajectories, fig3_aoi_vs_devices,
                                     fig4_uav_compute, fig5_aoi_vs_hop2,
                                     fig6_bs_aoi_vs_hop2_algos, fig7_tables, reference_setting,
                                     results_markdown, results_table_markdown,
                                     write_results_markdown)

__all__ = [
    "fig1_rewards", "fig2_trajectories", "fig3_aoi_vs_devices", "fig4_uav_compute",
    "fig5_aoi_vs_hop2", "fig6_bs_aoi_vs_hop2_algos", "fig7_tables", "reference_setting",
    "results_markdown", "results_table_markdown", "write_results_markdown",
]
