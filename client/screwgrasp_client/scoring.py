"""Re-scoring candidate grasps: what :meth:`GraspClient.score` sends and the typed answer it returns.

A candidate is a 4x4 pose in a named convention (``screwgrasp``: our TCP, z approach, y closing;
``graspgen``, ``anygrasp``, ``contact_graspnet``, ``gpd``: docs/conventions.md); the service closes
the fingers on the cloud and ranks the candidates by the task's SOCP.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pydantic_core
from numpy.typing import ArrayLike, NDArray

from screwgrasp_client.bodies import Encoding, _points, plan_fields
from screwgrasp_client.errors import GraspServiceError

Array = NDArray[np.float64]


def _grasps(grasps: ArrayLike, widths: ArrayLike | None, depths: ArrayLike | None) -> list[dict[str, Any]]:
    """The candidates as the wire's grasp objects (``matrix`` rows, and ``width`` / ``depth`` where given)."""
    poses = np.asarray(grasps, dtype=np.float64)
    if poses.ndim == 2:
        poses = poses[None]
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise GraspServiceError(
            f"grasps must have shape (K, 4, 4), got {poses.shape}", code="invalid_input", field="grasps"
        )
    out: list[dict[str, Any]] = [{"matrix": p.tolist()} for p in poses]
    for key, values in (("width", widths), ("depth", depths)):
        if values is None:
            continue
        arr = np.broadcast_to(np.asarray(values, dtype=np.float64), (poses.shape[0],))
        for entry, value in zip(out, arr.tolist(), strict=True):
            entry[key] = value
    return out


def score_fields(grasps: ArrayLike, options: dict[str, Any]) -> dict[str, Any]:
    """The fields of a score request but the cloud: :func:`~screwgrasp_client.bodies.plan_fields`' and the grasps."""
    options = dict(options)
    candidates = _grasps(grasps, options.pop("widths", None), options.pop("depths", None))
    return {**plan_fields(options), "grasps": candidates}


def build_score_request(points: ArrayLike, encoding: Encoding, fields: dict[str, Any]) -> dict[str, Any]:
    """Httpx arguments for ``POST /v1/score``: the cloud packed as base64 float32 (``binary``) or as a list."""
    pts = _points(points)
    if encoding == "json":
        cloud: dict[str, Any] = {"points": pts.astype(np.float64).tolist()}
    else:
        packed = np.ascontiguousarray(pts, dtype="<f4").tobytes()
        cloud = {"cloud": {"count": int(pts.shape[0]), "data": base64.b64encode(packed).decode("ascii")}}
    return {"content": pydantic_core.to_json({**cloud, **fields}), "headers": {"content-type": "application/json"}}


def _rows(values: Sequence[Sequence[float | None]] | None) -> Array:
    """Contacts or normals, (2, 3), NaN where the answer has none (null over HTTP, empty over gRPC)."""
    if not values:
        return np.full((2, 3), np.nan)
    return np.array([[np.nan if v is None else v for v in row] for row in values], dtype=np.float64).reshape(2, 3)


@dataclass(frozen=True)
class ScoredGrasp:
    """One candidate, scored; request frame.

    Attributes:
        index: Its row in the grasps sent.
        rank: Its place in the answer (0 = best).
        graspable: The fingers close on the object without a collision.
        reason: ``no_contact``, ``too_wide``, ``collides`` or ``below_support``; ``None`` when graspable.
        detail: One line for people about ``reason``.
        eta: SOCP eta at its contacts, N m (a sequence: the least over its segments); ``None``
            when not graspable or infeasible.
        status: The SOCP's status, ``None`` when not solved.
        score: eta normalised over the feasible candidates, 0-1.
        segment_etas: eta per segment of the task, N m (``None`` where there is none).
        matrix: ``T_request,TCP`` in our convention (z approach, y closing), shape (4, 4).
        pregrasp_matrix: The pose backed off along the approach, shape (4, 4).
        opening: How far to open before closing, metres.
        width: Distance between the contacts, metres.
        contacts: The finger contacts, shape (2, 3), metres (NaN without contacts).
        normals: Their inward unit normals, shape (2, 3) (NaN without contacts).
    """

    index: int
    rank: int
    graspable: bool
    reason: str | None
    detail: str | None
    eta: float | None
    status: str | None
    score: float | None
    segment_etas: tuple[float | None, ...]
    matrix: Array
    pregrasp_matrix: Array
    opening: float
    width: float
    contacts: Array
    normals: Array

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> ScoredGrasp:
        """Parse one entry of ``candidates`` (HTTP's nulls or gRPC's NaN and empty lists)."""
        etas = tuple(None if e is None or math.isnan(e) else float(e) for e in body.get("segment_etas") or [])
        return cls(
            index=int(body["index"]),
            rank=int(body["rank"]),
            graspable=bool(body["graspable"]),
            reason=body.get("reason"),
            detail=body.get("detail"),
            eta=None if body.get("eta") is None else float(body["eta"]),
            status=body.get("status"),
            score=None if body.get("score") is None else float(body["score"]),
            segment_etas=etas,
            matrix=np.asarray(body["pose"]["matrix"], dtype=np.float64).reshape(4, 4),
            pregrasp_matrix=np.asarray(body["pregrasp"]["matrix"], dtype=np.float64).reshape(4, 4),
            opening=float(body["opening"]),
            width=float(body["width"]),
            contacts=_rows(body.get("contacts")),
            normals=_rows(body.get("normals")),
        )


@dataclass(frozen=True)
class ScoreResult:
    """Candidates ranked for the task.

    Attributes:
        frame_id: The request frame.
        convention: The convention the grasps were sent in.
        candidates: Every candidate, best first.
        object_frame: ``T_request,O`` of the metric (box centre, z up), shape (4, 4).
        box_center: The cloud's box centre (the default centre of mass), shape (3,), metres.
        box_extents: Its sizes, shape (3,), metres.
        timing_ms: Stage timings.
        raw: The whole response body.
    """

    frame_id: str
    convention: str
    candidates: list[ScoredGrasp]
    object_frame: Array
    box_center: Array
    box_extents: Array
    timing_ms: dict[str, float]
    raw: dict[str, Any]

    @property
    def best(self) -> ScoredGrasp | None:
        """The top candidate that can grasp and holds the object (an eta), or ``None``."""
        return next((c for c in self.candidates if c.eta is not None), None)

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> ScoreResult:
        """Parse a ``POST /v1/score`` response (or gRPC's ``ScoreResponse`` as a body)."""
        box = body["bounding_box"]
        return cls(
            frame_id=str(body["frame_id"]),
            convention=str(body["convention"]),
            candidates=[ScoredGrasp.from_json(c) for c in body["candidates"]],
            object_frame=np.asarray(body["object_frame"]["matrix"], dtype=np.float64).reshape(4, 4),
            box_center=np.asarray(box["center"], dtype=np.float64),
            box_extents=np.asarray(box["extents"], dtype=np.float64),
            timing_ms={k: float(v) for k, v in (body.get("timing_ms") or {}).items()},
            raw=body,
        )
