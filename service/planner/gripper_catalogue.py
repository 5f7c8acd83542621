"""The shipped parallel-jaw grippers, a request's gripper resolved against them, and GraspGen's gripper YAML.

Every length is in metres, in the TCP frame of :mod:`service.planner.gripper` (``z`` approach,
``y`` closing, origin midway between the fingertips' pads), with the gripper's base mounted on the
arm's flange (no coupling: add its thickness to ``tcp_offset`` and ``palm_height`` when there is
one). The two Robotiq descriptions are read off Robotiq's ROS description
(``robotiq_2f_85_gripper_visualization`` and ``robotiq_2f_140_gripper_visualization``,
ros-industrial: joint origins of the open hand, the pads' boxes, and the bounds of the base link's
and fingers' collision meshes), the openings off Robotiq's datasheet:

* **Robotiq 2F-85**: stroke 85 mm. The pads' centres sit 0.1303 m along the approach from the
  base (GraspGen's own ``depth`` for this hand is 0.130324 m: a test holds the two together);
  pads 22 mm wide and 37.5 mm long, so the fingertips reach 0.019 m past the TCP. The base
  housing is 75 mm x 85 mm and 90 mm tall (its top is the palm face, 0.040 m behind the TCP); the
  inner finger and pad are 31 mm thick along the closing axis; open, the linkage spans 148 mm
  along the closing axis (the palm box's length, so the knuckles are inside it).
* **Robotiq 2F-140**: stroke 140 mm (the description's thick rubber pads meet the object at
  128.6 mm when open: override ``max_opening`` for them). Pads' centres 0.177 m from the base,
  27 mm wide and 65 mm long (fingertips 0.0325 m past the TCP); the same base housing (palm face
  0.087 m behind the TCP); inner finger and pad 37 mm thick; open, the linkage spans 202 mm.

The Franka hand is :data:`~service.planner.gripper.PANDA` (its sources are in that module).
"""

from __future__ import annotations

from dataclasses import asdict, fields, replace
from typing import Any

from screwmetric.errors import InvalidInputError
from service.planner.gripper import PANDA, Gripper

ROBOTIQ_2F_85 = Gripper(
    name="robotiq_2f_85",
    max_opening=0.085,
    finger_depth=0.0403,
    finger_tip=0.019,
    finger_width=0.022,
    finger_thickness=0.031,
    palm_length=0.148,
    palm_width=0.075,
    palm_height=0.09,
    tcp_offset=0.1303,
    clearance=0.005,
)
ROBOTIQ_2F_140 = Gripper(
    name="robotiq_2f_140",
    max_opening=0.14,
    finger_depth=0.087,
    finger_tip=0.0325,
    finger_width=0.027,
    finger_thickness=0.037,
    palm_length=0.202,
    palm_width=0.075,
    palm_height=0.09,
    tcp_offset=0.177,
    clearance=0.005,
)
#: The shipped descriptions by name.
GRIPPERS: dict[str, Gripper] = {g.name: g for g in (PANDA, ROBOTIQ_2F_85, ROBOTIQ_2F_140)}
#: The lengths a description gives (every field but the name).
LENGTHS = tuple(f.name for f in fields(Gripper) if f.name != "name")


def resolve_gripper(name: str, given: dict[str, float]) -> Gripper:
    """The gripper a request names, with the lengths it ``given`` over the shipped description's.

    A name that is not shipped is an inline description: it must give every length.

    Raises:
        InvalidInputError: an unshipped name without every length (``field: gripper``), or a
            length that is not positive (``field: gripper.<length>``).
    """
    unknown = set(given) - set(LENGTHS)
    if unknown:
        raise InvalidInputError(
            f"gripper has no length {sorted(unknown)}; its lengths are {list(LENGTHS)}", field="gripper"
        )
    base = GRIPPERS.get(name)
    if base is None:
        missing = [k for k in LENGTHS if k not in given]
        if missing:
            raise InvalidInputError(
                f"gripper {name!r} is not shipped ({', '.join(GRIPPERS)}); an inline gripper gives every length, "
                f"and {missing} are missing",
                field="gripper",
            )
        return Gripper(name=name, **given)
    return Gripper(**(asdict(base) | given)) if given else base


def gripper_from_graspgen(config: dict[str, Any], *, name: str, base: str) -> dict[str, Any]:
    """An inline gripper from a GraspGen gripper YAML (already parsed) over a shipped description.

    GraspGen's YAML gives ``width`` (the fingers' distance fully open) and ``depth`` (base link to
    TCP along the approach, which is ``z`` in both conventions): they become ``max_opening`` and
    ``tcp_offset``; the palm face keeps its distance behind the TCP, so ``palm_height`` moves with
    ``depth``. Every other length (GraspGen keeps them in the hand's URDF) is ``base``'s.

    Returns:
        The gripper as a request gives it (``{"name", <every length>}``).

    Raises:
        InvalidInputError: ``width`` or ``depth`` missing or not positive, or ``base`` not shipped.
    """
    if base not in GRIPPERS:
        raise InvalidInputError(f"base gripper {base!r} is not shipped; use one of {list(GRIPPERS)}", field="base")
    values: dict[str, float] = {}
    for key in ("width", "depth"):
        value = config.get(key)
        if not isinstance(value, int | float) or isinstance(value, bool) or not value > 0:
            raise InvalidInputError(f"the GraspGen gripper needs a positive {key!r}, got {value!r}", field=key)
        values[key] = float(value)
    start = GRIPPERS[base]
    palm_height = round(values["depth"] - start.finger_depth, 9)
    if palm_height <= 0:
        raise InvalidInputError(
            f"depth {values['depth']} m is shorter than {base}'s fingers ({start.finger_depth} m)", field="depth"
        )
    gripper = replace(
        start, name=name, max_opening=values["width"], tcp_offset=values["depth"], palm_height=palm_height
    )
    return {"name": gripper.name, **{k: getattr(gripper, k) for k in LENGTHS}}
