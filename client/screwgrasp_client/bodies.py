"""What the clients send: the plan and metric request bodies, shared by HTTP and gRPC.

:func:`plan_fields` turns keyword options into the plan request's fields (the service's
``PlanParams``), :func:`plan_query` spells them as the query of a binary body, and
:func:`build_plan_request` gives httpx's arguments for ``POST /v1/plan`` in either encoding.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Literal

import numpy as np
import pydantic_core
from numpy.typing import ArrayLike

from screwgrasp_client.errors import GraspServiceError

Vec = Sequence[float] | ArrayLike
EnvContacts = Iterable[tuple[Vec, Vec]]
Encoding = Literal["binary", "json"]
#: Plan options given as 3-vectors (``x,y,z`` in the query of a binary request).
_VECTOR_OPTIONS = ("up", "object_hint")
#: Content-Type of a plan body that is one CDR-serialised ``sensor_msgs/msg/PointCloud2``.
POINTCLOUD2_MEDIA_TYPE = "application/x-ros2-pointcloud2"


def _vec(values: Vec, n: int, name: str) -> list[float]:
    arr = np.asarray(values, dtype=np.float64).ravel()
    if arr.shape != (n,):
        raise GraspServiceError(f"{name} must be {n} numbers", code="invalid_input", field=name)
    return [float(v) for v in arr]


def _points(points: ArrayLike) -> np.ndarray:
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise GraspServiceError(
            f"points must have shape (N, 3), got {arr.shape}", code="invalid_points", field="points"
        )
    return arr


def plan_fields(options: dict[str, Any]) -> dict[str, Any]:
    """The fields of a plan request but the points, as the JSON body has them.

    ``options`` are :meth:`GraspClient.plan`'s keyword arguments: ``screw_axis`` / ``screw_point``
    (or ``screw_l`` / ``screw_m``) become ``screw``, ``env_contacts`` pairs ``(point, normal)``
    become objects, ``screws`` (a sequence: mappings of ``axis`` + ``point`` or ``l`` + ``m``,
    ``angle`` and optional ``env_contacts`` pairs) becomes the segments, and options left
    ``None`` are left out (the service's defaults apply).
    """
    options = dict(options)
    segments = options.pop("screws", None)
    screw: dict[str, list[float]] = {}
    for key in ("axis", "point", "l", "m"):
        value = options.pop(f"screw_{key}", None)
        if value is not None:
            screw[key] = _vec(value, 3, f"screw_{key}")
    env = _env_contacts(options.pop("env_contacts", None) or [], "env_contacts")
    for key in _VECTOR_OPTIONS:
        if options.get(key) is not None:
            options[key] = _vec(options[key], 3, key)
    for key in ("gripper", "load", "contact"):  # JSON objects; vectors (lists, tuples, arrays) as lists of floats
        if options.get(key) is not None:
            options[key] = {
                k: v if v is None or isinstance(v, str | bool | int | float) else [float(x) for x in v]
                for k, v in options[key].items()
            }
    if options.get("include") is not None:
        options["include"] = [str(part) for part in options["include"]]
    task: dict[str, Any] = {"screw": screw} if screw or segments is None else {}
    if segments is not None:
        task["screws"] = [_segment(seg, i) for i, seg in enumerate(segments)]
    return {**task, "env_contacts": env, **{k: v for k, v in options.items() if v is not None}}


def _segment(segment: Mapping[str, Any], index: int) -> dict[str, Any]:
    """One ``screws`` entry as the wire has it (its screw, ``angle`` in radians, its contacts)."""
    name = f"screws[{index}]"
    out: dict[str, Any] = {k: _vec(segment[k], 3, f"{name}.{k}") for k in ("axis", "point", "l", "m") if k in segment}
    out["angle"] = float(segment["angle"])
    out["env_contacts"] = _env_contacts(segment.get("env_contacts", ()), f"{name}.env_contacts")
    return out


def _env_contacts(pairs: Any, name: str) -> list[dict[str, list[float]]]:
    """``(point, normal)`` pairs as the wire's contact objects (``name`` the field errors name)."""
    return [{"point": _vec(p, 3, name), "normal": _vec(n, 3, name)} for p, n in pairs]


def plan_query(fields: dict[str, Any]) -> list[tuple[str, str]]:
    """The query parameters of a binary or ``.npy`` plan request carrying ``fields`` (:func:`plan_fields`)."""
    params = [(f"screw_{k}", ",".join(map(repr, v))) for k, v in fields.get("screw", {}).items()]
    params += [("env_contact", ",".join(map(repr, e["point"] + e["normal"]))) for e in fields["env_contacts"]]
    for key, value in fields.items():
        if key in ("screw", "env_contacts"):
            continue
        if key == "screws":  # the segments: a JSON list
            params.append((key, pydantic_core.to_json(value).decode()))
            continue
        if key in _VECTOR_OPTIONS:
            params.append((key, ",".join(map(repr, value))))
        elif isinstance(value, bool):
            params.append((key, "true" if value else "false"))
        elif isinstance(value, dict):  # the gripper: a JSON object
            params.append((key, pydantic_core.to_json(value).decode()))
        elif isinstance(value, list):  # include: names separated by commas
            params.append((key, ",".join(value)))
        else:
            params.append((key, str(value)))
    return params


def build_plan_request(points: ArrayLike, encoding: Encoding, options: dict[str, Any]) -> dict[str, Any]:
    """Httpx request arguments for ``POST /v1/plan`` (content, params, headers)."""
    pts = _points(points)
    fields = plan_fields(options)
    if encoding == "json":
        body = {"points": pts.astype(np.float64).tolist(), **fields}
        # pydantic-core's encoder is far faster than the standard library's on 10^4 float triples.
        return {"content": pydantic_core.to_json(body), "headers": {"content-type": "application/json"}}
    return {
        "content": np.ascontiguousarray(pts, dtype="<f4").tobytes(),
        "params": plan_query(fields),
        "headers": {"content-type": "application/octet-stream"},
    }


def build_pointcloud2_request(message: bytes | bytearray | memoryview, options: dict[str, Any]) -> dict[str, Any]:
    """Httpx request arguments for ``POST /v1/plan`` of a CDR-serialised PointCloud2, options in the query.

    ``message`` is the message as ``rclpy.serialization.serialize_message`` gives it (or a bag
    record's bytes): the service reads its points and takes its header's frame and stamp.
    """
    if not isinstance(message, bytes | bytearray | memoryview):
        raise GraspServiceError(
            f"a PointCloud2 is sent as its serialised bytes, got {type(message).__name__}",
            code="invalid_points",
            field="points",
        )
    return {
        "content": bytes(message),
        "params": plan_query(plan_fields(options)),
        "headers": {"content-type": POINTCLOUD2_MEDIA_TYPE},
    }


def _metric_body(
    c1: Vec, n1: Vec, c2: Vec, n2: Vec, l: Vec, env: EnvContacts | None, params: dict[str, Any]
) -> dict[str, Any]:
    body: dict[str, Any] = {
        "c1": _vec(c1, 3, "c1"),
        "n1": _vec(n1, 3, "n1"),
        "c2": _vec(c2, 3, "c2"),
        "n2": _vec(n2, 3, "n2"),
        "l": _vec(l, 3, "l"),
        "env": [{"point": _vec(p, 3, "env"), "normal": _vec(n, 3, "env")} for p, n in (env or [])],
    }
    body.update({k: v for k, v in params.items() if v is not None})
    return body
