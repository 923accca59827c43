"""Figures: aggregation of sweep runs across seeds (``aggregate``), the paper's figures
(``figures``) and UAV trajectories (``trajectories``)."""
