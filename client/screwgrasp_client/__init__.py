"""screwgrasp-client: numpy in, typed results out, over HTTP (sync, async) or gRPC."""

from screwgrasp_client.errors import (
    AuthenticationError,
    BadRequestError,
    GraspServiceError,
    PayloadTooLargeError,
    RequestTimeoutError,
    ServerError,
    ServiceUnavailableError,
    TransportError,
)
from screwgrasp_client.evaluation import Evaluation
from screwgrasp_client.http import AsyncGraspClient, GraspClient
from screwgrasp_client.pose_checks import PoseChecks
from screwgrasp_client.scoring import ScoredGrasp, ScoreResult
from screwgrasp_client.types import (
    CloudReport,
    MetricResult,
    PlanResult,
    Pose,
    SegmentPlan,
    SequenceGrasp,
    SequencePlan,
    SupportPlane,
)

__all__ = [
    "AsyncGraspClient",
    "AuthenticationError",
    "BadRequestError",
    "CloudReport",
    "Evaluation",
    "GraspClient",
    "GraspServiceError",
    "GrpcGraspClient",
    "MetricResult",
    "PayloadTooLargeError",
    "PlanResult",
    "Pose",
    "PoseChecks",
    "RequestTimeoutError",
    "ScoreResult",
    "ScoredGrasp",
    "SegmentPlan",
    "SequenceGrasp",
    "SequencePlan",
    "ServerError",
    "ServiceUnavailableError",
    "SupportPlane",
    "TransportError",
]


def __getattr__(name: str) -> object:
    if name == "GrpcGraspClient":  # imported lazily: grpcio is an optional extra
        from screwgrasp_client.grpc import GrpcGraspClient

        return GrpcGraspClient
    raise AttributeError(name)
