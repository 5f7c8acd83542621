"""Wire schemas of the metric endpoint (``POST /v1/metric``): one grasp in {O}, its eta and forces."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from service.wire_base import DEFAULTS as _DEFAULTS
from service.wire_base import EnvContactIn, Vec3, WireModel


class MetricRequest(WireModel):
    """``POST /v1/metric`` and ``screwgrasp metric --request FILE``: one grasp to evaluate."""

    c1: Vec3 = Field(description="Finger 1 contact in {O}, metres.")
    n1: Vec3 = Field(description="Inward unit normal at c1.")
    c2: Vec3 = Field(description="Finger 2 contact in {O}, metres.")
    n2: Vec3 = Field(description="Inward unit normal at c2.")
    l: Vec3 = Field(description="Unit task-screw direction in {O}.")
    env: list[EnvContactIn] = Field(default_factory=list, description="Environment point contacts.")
    mu: float = Field(_DEFAULTS.mu, gt=0, description="Finger friction coefficient.")
    mu_env: float = Field(_DEFAULTS.mu_env, gt=0, description="Environment friction coefficient.")
    e_r: float = Field(_DEFAULTS.e_r, gt=0, description="Soft-finger torsion radius, metres.")
    f_max: float = Field(_DEFAULTS.f_max, gt=0, description="Largest normal force per finger, N.")
    mass: float = Field(_DEFAULTS.mass, ge=0, description="Object mass, kg.")
    gravity: Vec3 = Field(default_factory=lambda: list(_DEFAULTS.gravity), description="Gravity in {O}, m/s^2.")
    com: Vec3 = Field(default_factory=lambda: list(_DEFAULTS.com), description="Centre of mass in {O}, metres.")
    external_force: Vec3 = Field(
        default_factory=lambda: list(_DEFAULTS.external_force),
        description="Task load: the force the world applies to the object, N, in {O}.",
    )
    external_torque: Vec3 = Field(
        default_factory=lambda: list(_DEFAULTS.external_torque),
        description="The load's moment about {O}'s origin, N m (e.g. -tau_r l for a resisting screw).",
    )
    solver: Literal["fast", "reference"] = Field("fast", description="Fast conic path or the cvxpy reference.")


class FingerForceOut(WireModel):
    """Wrench of one finger at the optimum, in {O}."""

    force: Vec3 = Field(description="Contact force F_i, N.")
    normal_force: float = Field(description="Normal component f_i, N.")
    torsion: float = Field(description="Torsion tau_i about the inward normal, N m.")


class EnvForceOut(WireModel):
    """Force of one environment contact at the optimum, in {O}."""

    force: Vec3 = Field(description="Contact force G_k, N.")


class ForcesOut(WireModel):
    """All contact wrenches at the optimum."""

    fingers: list[FingerForceOut]
    env: list[EnvForceOut]


class MetricResponse(WireModel):
    """The metric of one grasp: eta (N m), the solver status and the contact wrenches."""

    eta: float | None = Field(
        description="Largest net moment about l while holding the object, N m; null unless feasible."
    )
    status: Literal[
        "optimal",
        "optimal_inaccurate",
        "infeasible",
        "infeasible_inaccurate",
        "unbounded",
        "max_iterations",
        "numerical_error",
    ]
    forces: ForcesOut | None
