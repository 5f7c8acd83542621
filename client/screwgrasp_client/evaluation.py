"""An FGE evaluation as the service reports it (``POST`` and ``GET /v1/evaluations``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Evaluation:
    """An FGE evaluation queued with ``POST /v1/evaluations``.

    Attributes:
        id: Its id.
        status: ``queued``, ``running``, ``done`` or ``failed``.
        trial_id: The trial's id.
        k: Network cells compared.
        m: SOCP cells compared.
        backend: ``in-process`` or ``dask tcp://…``.
        fge: FGE once done (None when every pair is infeasible).
        fge_at_1: FGE@1 once done.
        result: The whole FGE dict (with the baselines) once done.
        error: ``{"code", "message", "field"}`` once failed.
        raw: The whole response body.
    """

    id: str
    status: str
    trial_id: str
    k: int
    m: int
    backend: str
    fge: float | None
    fge_at_1: float | None
    result: dict[str, Any] | None
    error: dict[str, Any] | None
    raw: dict[str, Any] = field(repr=False)

    @property
    def finished(self) -> bool:
        """Whether the evaluation is ``done`` or ``failed``."""
        return self.status in ("done", "failed")

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> Evaluation:
        """Parse ``GET /v1/evaluations/{id}``."""
        result = body.get("result")
        return cls(
            id=str(body["id"]),
            status=str(body["status"]),
            trial_id=str(body["trial_id"]),
            k=int(body["k"]),
            m=int(body["m"]),
            backend=str(body["backend"]),
            fge=None if not result else result.get("fge"),
            fge_at_1=None if not result else result.get("fge_at_1"),
            result=result,
            error=body.get("error"),
            raw=body,
        )
