"""Reading plan and metric requests from HTTP bodies: JSON, binary float32 xyz and ``.npy``.

* ``application/json``: the whole :class:`~service.schemas.PlanRequest`, parsed by pydantic in JSON
  mode (``model_validate_json``).
* ``application/octet-stream``: the points as little-endian float32 ``x y z`` triples (12 bytes a
  point), the parameters in the query string (:func:`params_from_query`). The points become one
  numpy array straight from the bytes: no Python object per point.
* ``application/x-npy``: an ``.npy`` array of shape (N, 3), float32 or float64, loaded without
  pickle; parameters in the query string.
* ``application/x-ros2-pointcloud2``: one CDR-serialised ``sensor_msgs/msg/PointCloud2``
  (:mod:`service.ros`), parameters in the query string; its ``header.frame_id`` and
  ``header.stamp`` are the request's ``frame_id`` and ``stamp_ns`` (a query ``frame_id`` that
  names another frame is refused).
"""

from __future__ import annotations

import io
import json
from collections.abc import Iterable

import numpy as np
import pydantic
from numpy.typing import NDArray
from starlette.requests import Request

from screwmetric.errors import (
    InvalidInputError,
    InvalidPointsError,
    PayloadTooLargeError,
    UnsupportedMediaTypeError,
)
from service.cloud_convert import points_from_bytes
from service.ros import POINTCLOUD2_MEDIA_TYPE, cloud_from_cdr, with_cloud_header
from service.schemas import PlanParams, PlanRequest, plan_option_names
from service.validation import error_from_validation

PLAN_MEDIA_TYPES = ("application/json", "application/octet-stream", "application/x-npy", POINTCLOUD2_MEDIA_TYPE)
#: Query key -> field of ``screw`` (``x,y,z``).
_SCREW_KEYS = {"screw_axis": "axis", "screw_point": "point", "screw_l": "l", "screw_m": "m"}
#: Plan fields given as ``x,y,z`` and as they are: read off :class:`~service.schemas.PlanParams`.
_VECTOR_KEYS = plan_option_names("vector")
_SCALAR_KEYS = plan_option_names("scalar")
_LIST_KEYS = plan_option_names("list")
#: Plan fields given as JSON (an object; the sequence's list of segments).
_OBJECT_KEYS = {"gripper", "screws", "load", "contact"}


async def read_body(request: Request, max_bytes: int) -> bytes:
    """The request body, refusing (413) one larger than ``max_bytes`` before reading all of it."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > max_bytes:
        raise PayloadTooLargeError(f"the body is {declared} bytes; the limit is {max_bytes}", field="body")
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > max_bytes:
            raise PayloadTooLargeError(f"the body is over the limit of {max_bytes} bytes", field="body")
        chunks.append(chunk)
    return b"".join(chunks)


def _floats(key: str, text: str, count: int) -> list[float]:
    try:
        values = [float(v) for v in text.replace(" ", ",").split(",") if v]
    except ValueError as exc:
        raise InvalidInputError(f"{key} must be {count} comma-separated numbers, got {text!r}", field=key) from exc
    if len(values) != count:
        raise InvalidInputError(f"{key} must be {count} comma-separated numbers, got {text!r}", field=key)
    return values


def params_from_query(items: Iterable[tuple[str, str]]) -> PlanParams:
    """Plan parameters from query items (binary and ``.npy`` bodies).

    Keys: ``screw_axis`` + ``screw_point`` or ``screw_l`` + ``screw_m`` (``x,y,z``), ``up`` and
    ``object_hint`` (``x,y,z``, metres), ``env_contact`` (``px,py,pz,nx,ny,nz``, repeatable), and
    the scalars ``frame_id``, ``cloud_filter``, ``segment``, ``bbox_method``, ``grid_pitch``,
    ``threshold``, ``max_poses``, ``scorer``, ``heuristic``, ``certify``, ``rerank``; ``include``
    (names separated by commas, or the key repeated); ``gripper`` and ``load`` as JSON objects and ``screws``
    (a sequence, instead of the ``screw_*`` keys) as a JSON list of segments. Every field
    of :class:`~service.schemas.PlanParams` has its key (a test holds them to it). Unknown keys are
    refused.

    Raises:
        InvalidInputError: an unknown key or a malformed value.
    """
    data: dict[str, object] = {}
    lists: dict[str, list[str]] = {}
    screw: dict[str, list[float]] = {}
    env: list[dict[str, list[float]]] = []
    for key, value in items:
        if key in _SCREW_KEYS:
            screw[_SCREW_KEYS[key]] = _floats(key, value, 3)
        elif key in _VECTOR_KEYS:
            data[key] = _floats(key, value, 3)
        elif key == "env_contact":
            six = _floats(key, value, 6)
            env.append({"point": six[:3], "normal": six[3:]})
        elif key in _SCALAR_KEYS:
            data[key] = value
        elif key in _LIST_KEYS:  # "a,b", or the key repeated
            lists.setdefault(key, []).extend(v for v in value.replace(" ", ",").split(",") if v)
        elif key in _OBJECT_KEYS:
            try:
                data[key] = json.loads(value)
            except ValueError as exc:
                raise InvalidInputError(f"{key} must be JSON, got {value!r}", field=key) from exc
        else:
            raise InvalidInputError(f"unknown query parameter {key!r}", field=key)
    data.update(lists)
    if screw or "screws" not in data:
        data["screw"] = screw
    data["env_contacts"] = env
    try:
        return PlanParams.model_validate(data)
    except pydantic.ValidationError as exc:
        raise error_from_validation(exc) from exc


def media_type(request: Request) -> str:
    """The request's media type without parameters, lower case (JSON when absent)."""
    return request.headers.get("content-type", "application/json").split(";")[0].strip().lower() or "application/json"


def parse_plan(
    body: bytes, content_type: str, query: Iterable[tuple[str, str]], max_points: int
) -> tuple[NDArray[np.float64], PlanParams]:
    """Points (N, 3) and parameters of a plan request in any of the three encodings.

    Raises:
        InvalidInputError, InvalidPointsError: malformed body or parameters.
        PayloadTooLargeError: more than ``max_points`` points.
        UnsupportedMediaTypeError: another Content-Type.
    """
    params: PlanParams
    if content_type == "application/json":
        try:
            request = PlanRequest.model_validate_json(body)
        except pydantic.ValidationError as exc:
            raise error_from_validation(exc) from exc
        points = np.asarray(request.points, dtype=np.float64).reshape(-1, 3)
        request.points = []  # drop the 10^4 Python lists now: the garbage collector would walk them
        params = request
    elif content_type == "application/octet-stream":
        points = points_from_bytes(body)
        params = params_from_query(query)
    elif content_type == "application/x-npy":
        try:
            array = np.load(io.BytesIO(body), allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise InvalidPointsError(f"not a numeric .npy array: {exc}", field="points") from exc
        if array.dtype.kind not in "fiu" or array.ndim != 2 or array.shape[1] != 3:
            raise InvalidPointsError(
                f".npy cloud must be a numeric (N, 3) array, got {array.dtype} {array.shape}", field="points"
            )
        points = np.asarray(array, dtype=np.float64)
        params = params_from_query(query)
    elif content_type == POINTCLOUD2_MEDIA_TYPE:
        cloud = cloud_from_cdr(body)
        points, params = cloud.points, with_cloud_header(params_from_query(query), cloud)
    else:
        raise UnsupportedMediaTypeError(
            f"Content-Type {content_type!r} is not accepted; use one of {', '.join(PLAN_MEDIA_TYPES)}", field="body"
        )
    if points.shape[0] > max_points:
        raise PayloadTooLargeError(
            f"{points.shape[0]} points is over the limit of {max_points}; downsample the cloud", field="points"
        )
    return points, params
