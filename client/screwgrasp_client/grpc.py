"""gRPC client: :class:`GrpcGraspClient` (install with the ``grpc`` extra).

Responses become the same JSON bodies the HTTP API answers through the service's own generic
codec (``wire_codec``, generated with the stubs from ``proto/screwgrasp/v1/wire_codec.py``), so a
:class:`~screwgrasp_client.types.PlanResult` (and a trial file written from it) does not depend
on the transport.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from screwgrasp_client.bodies import EnvContacts, Vec, _metric_body, _points, plan_fields
from screwgrasp_client.errors import GraspServiceError, error_for_status
from screwgrasp_client.scoring import ScoreResult, score_fields
from screwgrasp_client.types import MetricResult, PlanResult

#: gRPC status code name -> the HTTP status the service uses for it.
_HTTP_OF = {
    "INVALID_ARGUMENT": 422,
    "UNAUTHENTICATED": 401,
    "RESOURCE_EXHAUSTED": 413,
    "UNAVAILABLE": 503,
    "DEADLINE_EXCEEDED": 504,
    "INTERNAL": 500,
}


def _stubs() -> tuple[Any, Any, Any, Any]:
    try:
        import grpc

        from screwgrasp_client._gen.screwgrasp.v1 import planner_pb2, planner_pb2_grpc, wire_codec
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise GraspServiceError(
            "gRPC support needs the grpc extra: pip install 'screwgrasp-client[grpc]'", code="missing_extra"
        ) from exc
    return grpc, planner_pb2, planner_pb2_grpc, wire_codec


class GrpcGraspClient:
    """Client of ``screwgrasp.v1.GraspPlanner``.

    Args:
        target: ``host:port`` of the gRPC server.
        token: Bearer token when the service requires one.
        timeout: Seconds per call.
    """

    def __init__(self, target: str = "127.0.0.1:50051", *, token: str | None = None, timeout: float = 30.0) -> None:
        self._grpc, self._pb, pb_grpc, self._codec = _stubs()
        self._channel = self._grpc.insecure_channel(target)
        self._stub = pb_grpc.GraspPlannerStub(self._channel)
        self._metadata = [("authorization", f"Bearer {token}")] if token else []
        self._timeout = timeout

    def __enter__(self) -> GrpcGraspClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the channel."""
        self._channel.close()

    def _call(self, method: Any, request: Any) -> Any:
        try:
            return method(request, timeout=self._timeout, metadata=self._metadata)
        except self._grpc.RpcError as exc:
            trailing = dict(exc.trailing_metadata() or ())
            body = json.loads(trailing["screwgrasp-error"]) if "screwgrasp-error" in trailing else {}
            raise error_for_status(_HTTP_OF.get(exc.code().name, 500), body) from exc

    def plan(self, points: ArrayLike, **options: Any) -> PlanResult:
        """As :meth:`screwgrasp_client.GraspClient.plan`, over gRPC (points as packed float32).

        ``options`` are that method's keyword arguments (``screw_axis``, ``env_contacts``,
        ``cloud_filter``, ``gripper``, ...); ``None`` leaves one unset (the service's default).
        """
        fields = plan_fields(options)
        points_bytes = np.ascontiguousarray(_points(points), dtype="<f4").tobytes()
        request = self._codec.body_to_message({**fields, "points": points_bytes}, self._pb.PlanRequest())
        reply = self._call(self._stub.Plan, request)
        return PlanResult.from_json(self._codec.message_to_body(reply))

    def score(self, points: ArrayLike, grasps: ArrayLike, **options: Any) -> ScoreResult:
        """As :meth:`screwgrasp_client.GraspClient.score`, over gRPC (points as packed float32)."""
        fields = score_fields(grasps, options)
        points_bytes = np.ascontiguousarray(_points(points), dtype="<f4").tobytes()
        request = self._codec.body_to_message({**fields, "points": points_bytes}, self._pb.ScoreRequest())
        return ScoreResult.from_json(self._codec.message_to_body(self._call(self._stub.Score, request)))

    def metric(
        self, *, c1: Vec, n1: Vec, c2: Vec, n2: Vec, l: Vec, env: EnvContacts | None = None, **params: Any
    ) -> MetricResult:
        """As :meth:`screwgrasp_client.GraspClient.metric`, over gRPC."""
        request = self._codec.body_to_message(_metric_body(c1, n1, c2, n2, l, env, params), self._pb.MetricRequest())
        return MetricResult.from_json(self._codec.message_to_body(self._call(self._stub.Metric, request)))
