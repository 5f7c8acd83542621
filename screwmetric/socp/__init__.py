"""The task-dependent grasp metric of DESIGN.md section 4, as a second-order cone program.

Two implementations that agree to 1e-6: :func:`solve_reference` (cvxpy, readable) and
:func:`solve_fast` / :func:`solve_batch` (the conic program built directly for Clarabel).
"""

from screwmetric.socp.fast import solve_batch, solve_fast
from screwmetric.socp.layout import make_environment
from screwmetric.socp.problem import GraspInstance, MetricParams, make_instance, tangent_basis
from screwmetric.socp.reference import solve_reference
from screwmetric.socp.result import BatchMetricResult, ContactForces, MetricResult, SolveStatus

__all__ = [
    "BatchMetricResult",
    "ContactForces",
    "GraspInstance",
    "MetricParams",
    "MetricResult",
    "SolveStatus",
    "make_environment",
    "make_instance",
    "solve_batch",
    "solve_fast",
    "solve_reference",
    "tangent_basis",
]
