"""The toe-stiffness study's published data, and model predictions compared with it.

Shared by ``toe_opt`` (per-subject tuning, spring-curve comparison) and ``gait_analysis``
(statistics, reports); it imports neither.
"""
