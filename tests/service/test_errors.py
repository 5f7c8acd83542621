"""The service's one table of statuses (service.errors) against DESIGN.md section 9 and HTTP's meanings."""

import inspect

import grpc
import pytest

import models.registry
import screwmetric.errors
import sim_harness.errors
from screwmetric.errors import RequestError, ScrewGraspError
from service.errors import INTERNAL, status_of
from service.grpc.server import grpc_code


def every_error_class() -> list[type[ScrewGraspError]]:
    found = []
    for module in (screwmetric.errors, models.registry, sim_harness.errors):
        found += [c for _, c in inspect.getmembers(module, inspect.isclass) if issubclass(c, ScrewGraspError)]
    return sorted(set(found), key=lambda c: c.__name__)


@pytest.mark.parametrize("cls", every_error_class(), ids=lambda c: c.__name__)
def test_a_request_error_is_a_4xx_and_the_rest_are_not(cls):
    """DESIGN.md section 9: every bad request gets a 4xx, never a 5xx; the service's own faults are 5xx."""
    status = status_of(cls("x"))
    if issubclass(cls, RequestError):
        assert 400 <= status.http < 500
        assert status.grpc in {"INVALID_ARGUMENT", "UNAUTHENTICATED", "RESOURCE_EXHAUSTED", "NOT_FOUND"}
    else:
        assert status.http >= 500
    assert hasattr(grpc.StatusCode, status.grpc)  # a real gRPC code name


@pytest.mark.parametrize(
    ("code", "http", "grpc_name"),
    [
        ("invalid_screw", 422, "INVALID_ARGUMENT"),  # section 9: a bad value is a 422
        ("object_too_wide", 422, "INVALID_ARGUMENT"),
        ("no_object_found", 422, "INVALID_ARGUMENT"),
        ("unauthorized", 401, "UNAUTHENTICATED"),  # a bad token
        ("payload_too_large", 413, "RESOURCE_EXHAUSTED"),  # oversized bodies
        ("unsupported_media_type", 415, "INVALID_ARGUMENT"),
        ("not_found", 404, "NOT_FOUND"),
        ("not_ready", 503, "UNAVAILABLE"),
        ("timeout", 504, "DEADLINE_EXCEEDED"),
        ("solver_error", 500, "INTERNAL"),
        ("model_error", 500, "INTERNAL"),
        ("simulation_error", 500, "INTERNAL"),
    ],
)
def test_the_statuses_of_the_design(code, http, grpc_name):
    (cls,) = [c for c in every_error_class() if c.code == code]
    exc = cls("x")
    assert status_of(exc) == (http, grpc_name)
    assert grpc_code(exc) == getattr(grpc.StatusCode, grpc_name)


def test_an_unlisted_error_is_internal():
    assert status_of(ScrewGraspError("x", code="internal_error")) == INTERNAL == (500, "INTERNAL")
