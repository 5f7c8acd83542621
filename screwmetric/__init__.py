"""Geometry and the task-dependent grasp metric: the bottom layer of screwgrasp.

Pure numpy / scipy / cvxpy / clarabel (open3d only for file I/O and the minimal box). Nothing in
here imports models/, service/, sim_harness/ or client/.
"""

__version__ = "0.1.0"
