"""Results of the grasp metric: solver status, eta and the contact forces."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class SolveStatus(StrEnum):
    """Outcome of one SOCP solve, shared by the cvxpy reference and the fast path.

    ``optimal`` and ``optimal_inaccurate`` carry an eta; ``infeasible`` means the grasp cannot
    hold the object at all (it ranks below every feasible grasp); the rest are solver failures.
    """

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    INFEASIBLE_INACCURATE = "infeasible_inaccurate"
    UNBOUNDED = "unbounded"
    MAX_ITERATIONS = "max_iterations"
    NUMERICAL_ERROR = "numerical_error"

    @property
    def is_feasible(self) -> bool:
        """True when the solve produced an eta."""
        return self in (SolveStatus.OPTIMAL, SolveStatus.OPTIMAL_INACCURATE)

    @property
    def is_infeasible(self) -> bool:
        """True when the grasp was found unable to hold the object."""
        return self in (SolveStatus.INFEASIBLE, SolveStatus.INFEASIBLE_INACCURATE)


#: clarabel.SolverStatus names -> SolveStatus.
CLARABEL_STATUS = {
    "Solved": SolveStatus.OPTIMAL,
    "AlmostSolved": SolveStatus.OPTIMAL_INACCURATE,
    "PrimalInfeasible": SolveStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolveStatus.INFEASIBLE_INACCURATE,
    "DualInfeasible": SolveStatus.UNBOUNDED,
    "AlmostDualInfeasible": SolveStatus.UNBOUNDED,
    "MaxIterations": SolveStatus.MAX_ITERATIONS,
    "MaxTime": SolveStatus.MAX_ITERATIONS,
    "NumericalError": SolveStatus.NUMERICAL_ERROR,
    "InsufficientProgress": SolveStatus.NUMERICAL_ERROR,
    "Unsolved": SolveStatus.NUMERICAL_ERROR,
    "CallbackTerminated": SolveStatus.MAX_ITERATIONS,
}

#: cvxpy problem.status strings -> SolveStatus.
CVXPY_STATUS = {
    "optimal": SolveStatus.OPTIMAL,
    "optimal_inaccurate": SolveStatus.OPTIMAL_INACCURATE,
    "infeasible": SolveStatus.INFEASIBLE,
    "infeasible_inaccurate": SolveStatus.INFEASIBLE_INACCURATE,
    "unbounded": SolveStatus.UNBOUNDED,
    "unbounded_inaccurate": SolveStatus.UNBOUNDED,
    "user_limit": SolveStatus.MAX_ITERATIONS,
    "solver_error": SolveStatus.NUMERICAL_ERROR,
}


@dataclass(frozen=True)
class ContactForces:
    """The contact wrenches at the optimum, in {O}.

    Attributes:
        finger_forces: ``F_i``, shape (2, 3), newtons.
        finger_torsions: ``tau_i``, torsion about each inward normal, shape (2,), N m.
        finger_normal_forces: ``f_i``, shape (2,), newtons (0 <= f_i <= f_max).
        env_forces: ``G_k``, shape (K, 3), newtons.
    """

    finger_forces: Array
    finger_torsions: Array
    finger_normal_forces: Array
    env_forces: Array

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``{"fingers": [{"force", "normal_force", "torsion"}], "env": [{"force"}]}``."""
        return {
            "fingers": [
                {
                    "force": self.finger_forces[i].tolist(),
                    "normal_force": float(self.finger_normal_forces[i]),
                    "torsion": float(self.finger_torsions[i]),
                }
                for i in range(2)
            ],
            "env": [{"force": f.tolist()} for f in self.env_forces],
        }


@dataclass(frozen=True)
class MetricResult:
    """The grasp metric of one instance.

    Attributes:
        eta: Largest net moment about the task direction the grasp can apply while holding the
            object, N m (may be negative); ``None`` unless ``status.is_feasible``.
        status: Solver outcome.
        forces: Contact wrenches at the optimum, or ``None`` unless ``status.is_feasible``.
    """

    eta: float | None
    status: SolveStatus
    forces: ContactForces | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON form ``{"eta", "status", "forces"}`` of ``screwgrasp metric --json``."""
        return {
            "eta": self.eta,
            "status": self.status.value,
            "forces": None if self.forces is None else self.forces.to_dict(),
        }


@dataclass(frozen=True)
class BatchMetricResult:
    """Metrics of N instances that share one environment (one screw, many contact pairs).

    Attributes:
        eta: Shape (N,), N m; NaN where the status carries no eta.
        status: N statuses.
        finger_forces: Shape (N, 2, 3), NaN where infeasible.
        finger_torsions: Shape (N, 2).
        finger_normal_forces: Shape (N, 2).
        env_forces: Shape (N, K, 3).
    """

    eta: Array
    status: tuple[SolveStatus, ...]
    finger_forces: Array
    finger_torsions: Array
    finger_normal_forces: Array
    env_forces: Array

    def __len__(self) -> int:
        return int(self.eta.shape[0])

    @property
    def feasible(self) -> NDArray[np.bool_]:
        """Shape (N,), True where an eta was found."""
        return np.array([s.is_feasible for s in self.status], dtype=bool)

    def result(self, index: int) -> MetricResult:
        """The :class:`MetricResult` of instance ``index``."""
        status = self.status[index]
        if not status.is_feasible:
            return MetricResult(None, status, None)
        forces = ContactForces(
            self.finger_forces[index].copy(),
            self.finger_torsions[index].copy(),
            self.finger_normal_forces[index].copy(),
            self.env_forces[index].copy(),
        )
        return MetricResult(float(self.eta[index]), status, forces)
