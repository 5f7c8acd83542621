import pydantic
import pytest

from screwmetric.errors import InvalidScrewError
from screwmetric.socp import MetricParams, solve_fast
from service.convert import metric_request_to_domain, metric_result_to_wire
from service.schemas import MetricRequest

BODY = {"c1": [0, -0.03, 0], "n1": [0, 1, 0], "c2": [0, 0.03, 0], "n2": [0, -1, 0], "l": [1, 0, 0]}


def test_defaults_are_the_design_defaults():
    instance, params = metric_request_to_domain(MetricRequest.model_validate(BODY))
    assert params == MetricParams()
    assert instance.n_env == 0


def test_env_and_params_convert():
    body = {**BODY, "env": [{"point": [0.05, 0, -0.1], "normal": [0, 0, 1]}], "mass": 1.5, "com": [0, 0, 0.01]}
    instance, params = metric_request_to_domain(MetricRequest.model_validate(body))
    assert instance.n_env == 1
    assert params.mass == 1.5 and params.com == (0.0, 0.0, 0.01)


def test_result_round_trips_to_the_wire():
    instance, params = metric_request_to_domain(MetricRequest.model_validate(BODY))
    wire = metric_result_to_wire(solve_fast(instance, params))
    assert wire.status == "optimal"
    assert wire.forces is not None and len(wire.forces.fingers) == 2


@pytest.mark.parametrize(
    "bad",
    [{"extra": 1}, {"l": [1, 0]}, {"mu": 0}, {"mass": -1}, {"c1": [0, float("nan"), 0]}, {"solver": "gurobi"}],
)
def test_schema_refuses_bad_bodies(bad):
    with pytest.raises(pydantic.ValidationError):
        MetricRequest.model_validate({**BODY, **bad})


def test_domain_validation_still_applies():
    with pytest.raises(InvalidScrewError):
        metric_request_to_domain(MetricRequest.model_validate({**BODY, "l": [0, 0, 3]}))


def test_plan_request_refuses_unknown_fields_and_needs_one_screw_form():
    from service.convert import plan_params_to_domain
    from service.schemas import PlanRequest

    points = [[0.0, 0.0, 0.0]] * 3
    with pytest.raises(pydantic.ValidationError):
        PlanRequest.model_validate({"points": points, "screw": {"axis": [0, 0, 1], "point": [0, 0, 0]}, "bogus": 1})
    for screw in ({}, {"axis": [0, 0, 1]}, {"axis": [0, 0, 1], "point": [0, 0, 0], "l": [0, 0, 1], "m": [0, 0, 0]}):
        req = PlanRequest.model_validate({"points": points, "screw": screw})
        with pytest.raises(InvalidScrewError):
            plan_params_to_domain(req)
    req = PlanRequest.model_validate({"points": points, "screw": {"l": [0, 0, 1], "m": [0.1, 0, 0]}, "certify": True})
    screw, options = plan_params_to_domain(req)
    assert options.certify and options.gripper.max_opening == 0.08
    assert screw.m.tolist() == [0.1, 0.0, 0.0]
