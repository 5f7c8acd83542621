"""The one converter between wire schemas (:mod:`service.schemas`) and domain types."""

from __future__ import annotations

from screwmetric.socp.problem import GraspInstance, MetricParams, make_instance
from screwmetric.socp.result import MetricResult
from service.schemas import MetricRequest, MetricResponse


def metric_request_to_domain(request: MetricRequest) -> tuple[GraspInstance, MetricParams]:
    """Validate a metric request into a grasp instance and its parameters.

    Raises:
        InvalidInputError, InvalidScrewError, InvalidMetricParamsError: a value is out of range.
    """
    instance = make_instance(
        request.c1,
        request.n1,
        request.c2,
        request.n2,
        request.l,
        [e.point for e in request.env] or None,
        [e.normal for e in request.env] or None,
    )
    params = MetricParams(
        mu=request.mu,
        mu_env=request.mu_env,
        e_r=request.e_r,
        f_max=request.f_max,
        mass=request.mass,
        gravity=(request.gravity[0], request.gravity[1], request.gravity[2]),
        com=(request.com[0], request.com[1], request.com[2]),
    )
    return instance, params


def metric_result_to_wire(result: MetricResult) -> MetricResponse:
    """The wire form of a metric result."""
    return MetricResponse.model_validate(result.to_dict())
