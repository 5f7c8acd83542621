"""Wire schemas of ``POST /v1/score``: candidate grasps of any generator, re-ranked for the task.

The request is a :class:`~service.schemas.TaskParams` (frame, task, conditioning, hand, physics,
as a plan's) with the cloud and the candidates in a named pose convention
(:mod:`service.planner.grasp_conventions`); the answer ranks them with eta, contacts and the
reason for any that cannot grasp (:mod:`service.planner.rescore`).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from service.schemas import (
    BoundingBoxOut,
    CloudIn,
    CloudReportOut,
    Mat4,
    PoseFrameOut,
    TaskParams,
    Vec3,
    Vec4,
)
from service.wire_base import WireModel

#: Most candidates one score request may carry.
MAX_GRASPS = 2000
GraspConventionName = Literal["screwgrasp", "graspgen", "anygrasp", "contact_graspnet", "gpd"]


class GraspIn(WireModel):
    """One candidate grasp in the request's convention: a 4x4 ``matrix`` or a ``position`` and ``quaternion_xyzw``."""

    matrix: Mat4 | None = Field(None, description="T_request,grasp (rows), metres.")
    position: Vec3 | None = Field(None, description="Translation, metres (with quaternion_xyzw).")
    quaternion_xyzw: Vec4 | None = Field(None, description="Rotation as a unit quaternion x, y, z, w (with position).")
    width: float | None = Field(
        None,
        gt=0,
        description="The opening the generator gives, metres: the fingers start there (default: wide open).",
    )
    depth: float | None = Field(
        None, gt=0, description="anygrasp only: the grasp's depth, metres (graspnetAPI's Grasp.depth; default 0.02)."
    )


class ScoreParams(TaskParams):
    """Score parameters: the task and the object's cloud conditioning, the candidates and their convention."""

    convention: GraspConventionName = Field(
        "screwgrasp",
        description="How the candidates' poses are written: screwgrasp (our TCP), graspgen, anygrasp "
        "(graspnetAPI), contact_graspnet, gpd (docs/conventions.md).",
    )
    grasps: list[GraspIn] = Field(min_length=1, max_length=MAX_GRASPS, description="The candidates.")


class ScoreRequest(ScoreParams):
    """``POST /v1/score``: the cloud as ``points`` [[x, y, z], ...] or packed as ``cloud``, metres."""

    points: list[Vec3] | None = Field(None, description="The cloud (or give cloud).")
    cloud: CloudIn | None = Field(None, description="The cloud packed as base64 float32 (or give points).")


class ScoredGraspOut(WireModel):
    """One candidate, scored (request frame)."""

    index: int = Field(description="Its place in the request's grasps.")
    rank: int = Field(description="Its place in this answer (0 = best).")
    graspable: bool = Field(description="The fingers close on the object without a collision.")
    reason: Literal["no_contact", "too_wide", "collides", "below_support"] | None = Field(
        None, description="Why it cannot grasp (null when graspable)."
    )
    detail: str | None = Field(None, description="One line for people about reason.")
    eta: float | None = Field(None, description="SOCP eta at its contacts, N m (a sequence: the least); null if none.")
    status: str | None = Field(None, description="The SOCP's status (null when not solved).")
    score: float | None = Field(None, description="eta normalised over the feasible candidates, 0-1.")
    segment_etas: list[float | None] = Field(description="eta per segment of the task, N m.")
    pose: PoseFrameOut = Field(description="The grasp in our TCP convention (z approach, y closing).")
    pregrasp: PoseFrameOut = Field(description="The pose backed off along the approach.")
    opening: float = Field(description="Open the fingers this far before closing, metres.")
    width: float = Field(description="Distance between the contacts, metres (0 without contacts).")
    contacts: list[list[float | None]] = Field(description="Finger contacts (-y pad first), metres; null without.")
    normals: list[list[float | None]] = Field(description="Their inward unit normals; null without contacts.")


class ScoreResponse(WireModel):
    """``POST /v1/score`` response and ``screwgrasp score --json`` output."""

    frame_id: str
    conventions: dict[str, str]
    convention: str = Field(description="The convention the request's grasps were written in.")
    candidates: list[ScoredGraspOut] = Field(description="Every candidate, best first.")
    object_frame: PoseFrameOut = Field(description="T_request,O of the SOCP (box centre, z up).")
    bounding_box: BoundingBoxOut
    cloud: CloudReportOut
    gripper: dict[str, float | str]
    timing_ms: dict[str, float]
