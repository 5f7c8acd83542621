"""Wire schemas (pydantic) of the trials and evaluations the FGE worker takes (DESIGN.md section 6).

``POST /v1/evaluations`` and the trial files of ``screwgrasp fge run``; the plan's own schemas, which
a trial carries, are :mod:`service.schemas`'.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from service.schemas import CloudIn, PlanParams, Vec3, WireModel

TrialId = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")]


class TrialIn(WireModel):
    """One trial for the FGE worker: a cloud, its task screw and what the harness saw (docs/fge.md).

    Written by the harness (through ``screwgrasp_client.trials``) or by hand, one JSON file per trial.
    """

    format: Literal["screwgrasp.trial"] = "screwgrasp.trial"
    version: Literal[1] = 1
    trial_id: TrialId
    object: str = Field("unknown", description="Object name (the report groups by it).")
    task: str = Field("unknown", description="Task name, e.g. pivot, pour, screw, random.")
    seed: int = Field(0, description="Seed of the trial (the random baseline's draws use it).")
    source: Literal["simulated", "real"] = Field(
        "simulated", description="Sets the default k and m: 10 and 100 simulated, 5 and 50 real."
    )
    cloud: CloudIn
    plan: PlanParams = Field(description="The plan request's parameters: frame, screw, up, environment contacts.")
    response: dict[str, Any] | None = Field(None, description="The service's plan response, when the trial has one.")
    meta: dict[str, Any] = Field(default_factory=dict, description="Anything else (the harness's outcome).")


class EvaluationRequest(WireModel):
    """``POST /v1/evaluations``: a trial and the FGE's k and m (the trial's source sets the defaults)."""

    trial: TrialIn
    k: int | None = Field(None, ge=1, le=1000, description="Network cells compared.")
    m: int | None = Field(None, ge=2, le=10000, description="SOCP cells compared (m > k).")


_FGE_DOC = "Best normalised SOCP eta among the ranking's top k, in [0, 1]; null when every pair is infeasible."
_FGE_AT_1_DOC = "Normalised SOCP eta of the ranking's top cell over all occupied cells, in [0, 1]."


class BaselineOut(WireModel):
    """FGE and FGE@1 of a baseline ranking."""

    fge: float | None = Field(description=_FGE_DOC)
    fge_at_1: float | None = Field(description=_FGE_AT_1_DOC)


class FgeOut(WireModel):
    """FGE of one trial (``screwgrasp fge eval --json``); etas within 1e-8 N m of each other are ties."""

    fge: float | None = Field(description=_FGE_DOC.replace("ranking's", "network's"))
    fge_at_1: float | None = Field(description=_FGE_AT_1_DOC.replace("ranking's", "network's"))
    k: int = Field(description="Network cells compared.")
    m: int = Field(description="SOCP cells compared.")
    occupied_cells: int = Field(description="Occupied cells on all candidate face pairs.")
    infeasible_cells: int = Field(description="Occupied cells the SOCP finds infeasible.")
    eta_best_network: float | None = Field(description="SOCP eta of the network's top cell, N m; null when infeasible.")
    eta_best_socp: float | None = Field(description="Best SOCP eta over the occupied cells, N m.")
    baselines: dict[str, BaselineOut] = Field(
        description="random (mean over draws) and centre (nearest the box centre)."
    )
    scorer: str = Field("network", description="network, or socp where the trial lay outside its training envelope.")
    box_extents: Vec3 | None = Field(
        None, description="The plan's box sides (long horizontal, short horizontal, up), metres."
    )


class ErrorOut(WireModel):
    """The ``error`` of DESIGN.md section 9."""

    code: str
    message: str
    field: str | None = None


class EvaluationOut(WireModel):
    """``GET /v1/evaluations/{id}``: where an evaluation stands, and its FGE once done."""

    id: str
    status: Literal["queued", "running", "done", "failed"]
    trial_id: str
    object: str
    task: str
    k: int
    m: int
    backend: str = Field(description="'dask tcp://…' or 'in-process'.")
    submitted_at: float = Field(description="Unix time, seconds.")
    finished_at: float | None = None
    result: FgeOut | None = None
    error: ErrorOut | None = None
