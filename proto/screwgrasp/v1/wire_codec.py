"""The one codec between the HTTP JSON bodies and the gRPC messages of ``screwgrasp.v1``.

Every message has the fields of the JSON body of the same name (planner.proto says so), so the
conversion is generic, driven by the message descriptors:

* a message field is a nested object, a repeated message a list of them, a map a dict;
* a field with presence (``optional``, or a message) that is unset is ``None`` in the body, and
  ``None`` in a body leaves it unset;
* a repeated double with the ``(shape)`` option is nested as rows in the body (a 4 x 4 matrix),
  flat and row-major in the message;
* 64-bit integers stay Python ints (``json_format`` would make them strings).

This file lives once in the repository, in ``proto/screwgrasp/v1/``; the proto build
(``scripts/gen_proto.sh``, the client's ``setup.py``) copies it beside the generated
``planner_pb2`` of the service and of the client, so that both ends convert with the same code.
"""

from __future__ import annotations

from typing import Any, TypeVar

from google.protobuf.descriptor import Descriptor, FieldDescriptor
from google.protobuf.message import Message

from . import planner_pb2

_SHAPE = planner_pb2.shape
M = TypeVar("M", bound=Message)


def _shape(field: FieldDescriptor) -> tuple[int, int] | None:
    options = field.GetOptions()
    if not options.HasExtension(_SHAPE):
        return None
    shape = options.Extensions[_SHAPE]
    return int(shape.rows), int(shape.cols)


def _is_map(field: FieldDescriptor) -> bool:
    return field.type == FieldDescriptor.TYPE_MESSAGE and field.message_type.GetOptions().map_entry


def _repeated(field: FieldDescriptor) -> bool:
    return bool(field.is_repeated)


def message_to_body(message: Message, *, drop_empty: bool = False) -> dict[str, Any]:
    """The JSON body of a message (see the module docstring).

    Args:
        message: Any ``screwgrasp.v1`` message.
        drop_empty: Leave out unset fields and empty repeated ones instead of giving ``None`` and
            ``[]`` (for requests: the HTTP schema's defaults then apply, as for a JSON body
            without the field).
    """
    body: dict[str, Any] = {}
    for field in message.DESCRIPTOR.fields:
        name = field.name
        value = getattr(message, name)
        if _is_map(field):
            entry = field.message_type.fields_by_name["value"]
            if entry.type == FieldDescriptor.TYPE_MESSAGE:
                body[name] = {k: message_to_body(v) for k, v in value.items()}
            else:
                body[name] = dict(value)
        elif _repeated(field):
            if field.type == FieldDescriptor.TYPE_MESSAGE:
                items: list[Any] = [message_to_body(v, drop_empty=drop_empty) for v in value]
            else:
                items = list(value)
                shape = _shape(field)
                if shape is not None and items:
                    rows, cols = shape
                    items = [items[r * cols : (r + 1) * cols] for r in range(rows)]
            if items or not drop_empty:
                body[name] = items
        elif field.has_presence and not message.HasField(name):
            if not drop_empty:
                body[name] = None
        elif field.type == FieldDescriptor.TYPE_MESSAGE:
            body[name] = message_to_body(value, drop_empty=drop_empty)
        else:
            body[name] = value
    return body


def _fill(message: Message, body: dict[str, Any], descriptor: Descriptor) -> None:
    for name, value in body.items():
        field = descriptor.fields_by_name.get(name)
        if field is None:
            raise KeyError(f"{descriptor.full_name} has no field {name!r}")
        if value is None:
            continue
        target = getattr(message, name)
        if _is_map(field):
            entry = field.message_type.fields_by_name["value"]
            for key, item in value.items():
                if entry.type == FieldDescriptor.TYPE_MESSAGE:
                    _fill(target[key], item, entry.message_type)
                else:
                    target[key] = item
        elif _repeated(field):
            if field.type == FieldDescriptor.TYPE_MESSAGE:
                for item in value:
                    _fill(target.add(), item, field.message_type)
            elif _shape(field) is not None:
                target.extend(v for row in value for v in row)
            else:
                target.extend(value)
        elif field.type == FieldDescriptor.TYPE_MESSAGE:
            _fill(target, value, field.message_type)
            target.SetInParent()  # an empty nested object is still set
        else:
            setattr(message, name, value)


def body_to_message(body: dict[str, Any], message: M) -> M:
    """Fill ``message`` (an empty ``screwgrasp.v1`` message) from its JSON body; returns it.

    Raises:
        KeyError: the body has a field the message does not (the two schemas disagree).
    """
    _fill(message, body, message.DESCRIPTOR)
    return message
