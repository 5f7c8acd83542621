import json

import pydantic
import pytest

from screwmetric.errors import InvalidScrewError
from screwmetric.socp import MetricParams, solve_fast
from service.convert import metric_request_to_domain, metric_result_to_wire
from service.errors import status_of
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


# --- cloud conditioning options and the cloud report ------------------------------------------

PLAN = {"points": [[0.0, 0.0, 0.0]] * 3, "screw": {"axis": [0, 0, 1], "point": [0, 0, 0]}}


def test_cloud_options_default_to_robust_one_object_no_hint():
    from service.convert import plan_params_to_domain
    from service.schemas import PlanRequest

    _, options = plan_params_to_domain(PlanRequest.model_validate(PLAN))
    assert (options.cloud_filter, options.segment, options.object_hint) == ("robust", "none", None)


def test_cloud_options_reach_plan_options_from_json():
    from service.convert import plan_params_to_domain
    from service.planner.types import PlanOptions
    from service.schemas import PlanRequest

    body = {**PLAN, "cloud_filter": "none", "segment": "auto", "object_hint": [0.5, 0.1, 0.05]}
    _, options = plan_params_to_domain(PlanRequest.model_validate_json(json.dumps(body)))
    assert options == PlanOptions(cloud_filter="none", segment="auto", object_hint=(0.5, 0.1, 0.05))
    assert isinstance(options.object_hint, tuple)


def test_a_contact_model_reaches_the_plan_s_metric_parameters_and_nothing_else():
    from service.convert import plan_params_to_domain
    from service.planner.types import PlanOptions
    from service.schemas import PlanRequest

    body = {**PLAN, "contact": {"mu": 0.5, "f_max": 40.0}}
    _, options = plan_params_to_domain(PlanRequest.model_validate_json(json.dumps(body)))
    assert options.params == MetricParams(mu=0.5, f_max=40.0)  # the others keep DESIGN.md's
    assert options == PlanOptions(params=MetricParams(mu=0.5, f_max=40.0))
    with pytest.raises(pydantic.ValidationError, match="f_max"):
        PlanRequest.model_validate({**PLAN, "contact": {"f_max": -1.0}})
    with pytest.raises(pydantic.ValidationError, match="grip"):
        PlanRequest.model_validate({**PLAN, "contact": {"grip": 40.0}})


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"cloud_filter": "foo"}, "cloud_filter"),
        ({"segment": "yes"}, "segment"),
        ({"object_hint": [0.5, 0.1]}, "object_hint"),
        ({"object_hint": [0.5, 0.1, 0.05, 1.0]}, "object_hint"),
        ({"object_hint": "0.5,0.1,0.05"}, "object_hint"),
    ],
)
def test_bad_cloud_options_name_their_field(extra, field):
    from service.schemas import PlanRequest
    from service.validation import error_from_validation

    with pytest.raises(pydantic.ValidationError) as info:
        PlanRequest.model_validate({**PLAN, **extra})
    error = error_from_validation(info.value)
    assert error.code == "invalid_input" and status_of(error).http == 422
    assert error.field == field


def test_non_finite_object_hint_is_refused():
    from service.schemas import PlanRequest

    with pytest.raises(pydantic.ValidationError):
        PlanRequest.model_validate_json(json.dumps({**PLAN, "object_hint": [0.5, 0.1, float("nan")]}))


def test_cloud_report_body_is_the_wire_contract():
    from service.convert import cloud_report_to_body
    from service.schemas import CloudReportOut
    from tests.service.fakes import PLAIN_REPORT, SCENE_REPORT

    scene = cloud_report_to_body(SCENE_REPORT)
    assert scene == {
        "received": 5200,
        "kept": 3905,
        "outliers": 17,
        "support": 1203,
        "other": 75,
        "clusters": 2,
        "cloud_filter": "robust",
        "segment": "auto",
        "estimator": "edge_fit",
        "noise_m": 0.00093,
        "support_plane": {"normal": [0.0, 0.6, 0.8], "offset": -0.012, "points": 1203},
    }
    assert CloudReportOut.model_validate(scene).model_dump(mode="json") == scene
    plain = cloud_report_to_body(PLAIN_REPORT)
    assert plain["noise_m"] is None and plain["support_plane"] is None
    assert CloudReportOut.model_validate(plain).model_dump(mode="json") == plain
    assert json.loads(json.dumps(scene)) == scene  # plain JSON data (no numpy scalars)
    for key in ("received", "kept", "outliers", "support", "other", "clusters"):
        assert type(scene[key]) is int


def test_numpy_counts_become_plain_numbers():
    import dataclasses

    import numpy as np

    from service.convert import cloud_report_to_body
    from tests.service.fakes import SCENE_REPORT

    report = dataclasses.replace(SCENE_REPORT, kept=np.int64(3905), noise=np.float64(0.00093))
    body = cloud_report_to_body(report)
    assert type(body["kept"]) is int and type(body["noise_m"]) is float
    # The standard library writes them (it refuses numpy scalars), and the values come back.
    back = json.loads(json.dumps(body))
    assert back["kept"] == 3905 and back["noise_m"] == 0.00093


def test_plan_body_carries_the_cloud_and_is_a_plan_response():
    from service.convert import cloud_report_to_body, plan_result_to_body
    from service.schemas import PlanResponse
    from tests.service.fakes import SCENE_REPORT, plan_result

    body = plan_result_to_body(plan_result(), "base")
    assert body["cloud"] == cloud_report_to_body(SCENE_REPORT)
    wire = PlanResponse.model_validate(body)  # exactly the schema's fields, no extra ones
    assert wire.model_dump(mode="json")["cloud"] == body["cloud"]
    assert set(PlanResponse.model_json_schema()["properties"]) == set(body)


def test_the_fge_wire_schema_mirrors_the_domain_result_field_for_field():
    """FgeOut (wire) and FgeResult (domain) are kept apart on purpose; this holds them to one list of fields."""
    import dataclasses

    from service.planner.fge import BaselineScores, FgeResult
    from service.worker.schemas import BaselineOut, FgeOut

    assert [f.name for f in dataclasses.fields(FgeResult)] == list(FgeOut.model_fields)
    assert [f.name for f in dataclasses.fields(BaselineScores)] == list(BaselineOut.model_fields)
