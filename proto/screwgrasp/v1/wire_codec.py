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

from typing import Any, NamedTuple, TypeVar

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


# What a field is, for the conversion: read once per message type from its descriptor (reading a
# field's options and types on every conversion took most of a plan response's).
_MAP_OF_MESSAGES, _MAP, _REPEATED_MESSAGES, _REPEATED, _MESSAGE, _SCALAR = range(6)


class _Field(NamedTuple):
    name: str
    kind: int
    shape: tuple[int, int] | None  # a repeated double's (rows, cols), else None
    has_presence: bool
    message_type: Descriptor | None  # of a message field, a repeated one, or a map's values


class _Table(NamedTuple):
    fields: tuple[_Field, ...]  # in declaration order
    by_name: dict[str, _Field]


_TABLES: dict[str, _Table] = {}


def _table(descriptor: Descriptor) -> _Table:
    """The fields of a message type (built on first use)."""
    found = _TABLES.get(descriptor.full_name)
    if found is None:
        fields = []
        for field in descriptor.fields:
            sub = field.message_type if field.type == FieldDescriptor.TYPE_MESSAGE else None
            if sub is not None and sub.GetOptions().map_entry:
                value = sub.fields_by_name["value"]
                is_message = value.type == FieldDescriptor.TYPE_MESSAGE
                kind, sub = (_MAP_OF_MESSAGES, value.message_type) if is_message else (_MAP, None)
            elif field.is_repeated:
                kind = _REPEATED_MESSAGES if sub is not None else _REPEATED
            else:
                kind = _MESSAGE if sub is not None else _SCALAR
            fields.append(_Field(field.name, kind, _shape(field), bool(field.has_presence), sub))
        found = _TABLES[descriptor.full_name] = _Table(tuple(fields), {f.name: f for f in fields})
    return found


def message_to_body(message: Message, *, drop_empty: bool = False) -> dict[str, Any]:
    """The JSON body of a message (see the module docstring).

    Args:
        message: Any ``screwgrasp.v1`` message.
        drop_empty: Leave out unset fields and empty repeated ones instead of giving ``None`` and
            ``[]`` (for requests: the HTTP schema's defaults then apply, as for a JSON body
            without the field).
    """
    body: dict[str, Any] = {}
    for field in _table(message.DESCRIPTOR).fields:
        name, kind = field.name, field.kind
        value = getattr(message, name)
        if kind == _MAP_OF_MESSAGES:
            body[name] = {k: message_to_body(v) for k, v in value.items()}
        elif kind == _MAP:
            body[name] = dict(value)
        elif kind in (_REPEATED_MESSAGES, _REPEATED):
            if kind == _REPEATED_MESSAGES:
                items: list[Any] = [message_to_body(v, drop_empty=drop_empty) for v in value]
            else:
                items = list(value)
                if field.shape is not None and items:
                    rows, cols = field.shape
                    items = [items[r * cols : (r + 1) * cols] for r in range(rows)]
            if items or not drop_empty:
                body[name] = items
        elif field.has_presence and not message.HasField(name):
            if not drop_empty:
                body[name] = None
        elif kind == _MESSAGE:
            body[name] = message_to_body(value, drop_empty=drop_empty)
        else:
            body[name] = value
    return body


def _fill(message: Message, body: dict[str, Any], descriptor: Descriptor) -> None:
    by_name = _table(descriptor).by_name
    for name, value in body.items():
        field = by_name.get(name)
        if field is None:
            raise KeyError(f"{descriptor.full_name} has no field {name!r}")
        if value is None:
            continue
        target = getattr(message, name)
        kind = field.kind
        if kind == _MAP_OF_MESSAGES:
            assert field.message_type is not None
            for key, item in value.items():
                _fill(target[key], item, field.message_type)
        elif kind == _MAP:
            for key, item in value.items():
                target[key] = item
        elif kind == _REPEATED_MESSAGES:
            assert field.message_type is not None
            for item in value:
                _fill(target.add(), item, field.message_type)
        elif kind == _REPEATED and field.shape is not None:
            target.extend(v for row in value for v in row)
        elif kind == _REPEATED:
            target.extend(value)
        elif kind == _MESSAGE:
            assert field.message_type is not None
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
