"""One definition of the plan options (service.schemas.PlanParams); every surface is held to it.

JSON bodies are PlanParams itself. The others derive from it or must cover it: the proto's
PlanRequest (converted by the generic codec), the binary/``.npy`` query parameters, the clients'
keyword arguments and the CLI's flags. A new plan option that one of them lacks fails here.
"""

import inspect

import pytest
from screwgrasp_client import AsyncGraspClient, GraspClient

from screwgrasp.cli.plan import plan as plan_command
from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
from service.http.bodies import params_from_query
from service.schemas import PlanParams

FIELDS = set(PlanParams.model_fields)
#: How each surface spells the fields that are not one name there.
SCREW = {"screw_axis", "screw_point", "screw_l", "screw_m"}


def test_the_proto_request_has_every_plan_option():
    assert {f.name for f in pb.PlanRequest.DESCRIPTOR.fields} == FIELDS | {"points", "pointcloud2"}


#: A value for every field, none of them the default (a query parameter's text).
QUERY = [
    ("screw_axis", "1,0,0"),
    ("screw_point", "0.5,0.1,0"),
    ("frame_id", "camera"),
    ("stamp_ns", "1734267000250000000"),
    ("format", "ros"),
    ("up", "0,0,-1"),
    ("cloud_filter", "none"),
    ("segment", "auto"),
    ("object_hint", "0.5,0.1,0.05"),
    ("bbox_method", "pca"),
    ("grid_pitch", "0.02"),
    ("threshold", "0.5"),
    ("max_poses", "3"),
    ("scorer", "socp"),
    ("heuristic", "random"),
    ("certify", "true"),
    ("rerank", "8"),
    ("include", "grid,point_scores"),
    ("include", "region_points"),
    ("env_contact", "0.5,0.1,0,0,0,1"),
    ("gripper", '{"max_opening": 0.085}'),
    ("screws", '[{"axis": [0, 0, 1], "point": [0.5, 0.1, 0], "angle": 0.5}]'),
    ("load", '{"mass": 1.2, "torque": [0, 0, -0.3]}'),
    ("contact", '{"mu": 0.5, "f_max": 40}'),
]


def test_every_plan_option_has_its_query_parameter():
    params = params_from_query(QUERY)
    assert params.model_fields_set == FIELDS  # every field given, none left to its default
    defaults = PlanParams(screw={"axis": [1, 0, 0], "point": [0, 0, 0]})
    for name in FIELDS - {"screw"}:
        assert getattr(params, name) != getattr(defaults, name), name
    assert params.gripper.max_opening == 0.085
    assert params.screws is not None and params.screws[0].angle == 0.5
    assert params.load is not None and params.load.mass == 1.2 and params.load.torque == [0, 0, -0.3]
    assert params.contact is not None and (params.contact.mu, params.contact.f_max) == (0.5, 40.0)


@pytest.mark.parametrize("client", [GraspClient, AsyncGraspClient])
def test_the_clients_take_every_plan_option(client):
    sync = set(inspect.signature(GraspClient.plan).parameters) - {"self", "points"}
    assert sync == (FIELDS - {"screw"}) | SCREW
    if client is AsyncGraspClient:  # it takes **options and builds the same request
        kinds = {p.kind for p in inspect.signature(client.plan).parameters.values()}
        assert inspect.Parameter.VAR_KEYWORD in kinds


def test_the_cli_takes_every_plan_option():
    spelled = {"bbox": "bbox_method", "env_contact": "env_contacts", "screw_axis": "screw", "screw_point": "screw"}
    spelled["answer_format"] = "format"
    names = {spelled.get(n, n) for n in inspect.signature(plan_command).parameters}
    assert names >= FIELDS, FIELDS - names


def test_the_wire_defaults_are_the_planner_s():
    """An empty plan request plans with PlanOptions' defaults (the wire repeats them as literals)."""
    import dataclasses

    from service.convert import plan_params_to_domain
    from service.planner.types import PlanOptions

    _, options = plan_params_to_domain(PlanParams(screw={"axis": [1, 0, 0], "point": [0, 0, 0]}))
    assert options == dataclasses.replace(PlanOptions(), env_contacts=())


def test_every_default_model_is_the_registry_s():
    """One name for the default network: the CLI, the settings and the FGE worker take models.names'."""
    from models.registry import DEFAULT_MODEL
    from screwgrasp.cli.fge import fge_run
    from service.settings import ServiceSettings
    from service.worker.batch import run_batch

    assert inspect.signature(plan_command).parameters["model"].default == DEFAULT_MODEL
    assert inspect.signature(fge_run).parameters["model"].default == DEFAULT_MODEL
    assert inspect.signature(run_batch).parameters["model"].default == DEFAULT_MODEL
    assert ServiceSettings().model == DEFAULT_MODEL


def test_an_unknown_include_part_is_refused_naming_the_field():
    from screwmetric.errors import InvalidInputError

    with pytest.raises(InvalidInputError) as err:
        params_from_query([("screw_axis", "0,0,1"), ("screw_point", "0,0,0"), ("include", "grid,everything")])
    assert err.value.field is not None and err.value.field.startswith("include")
