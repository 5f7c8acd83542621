"""Grasp poses in other grasp generators' conventions, to and from our TCP convention.

Ours (``screwgrasp``, docs/conventions.md "Gripper TCP frame"): a grasp is ``T_frame_tcp`` with
``z`` = approach (into the object), ``y`` = closing direction, ``x = y x z``, origin midway between
the fingers at the TCP, ``gripper.tcp_offset`` along ``z`` from the flange; the fingertips reach
``gripper.finger_tip`` past the TCP and the palm face is ``gripper.finger_depth`` behind it.

Every other convention here differs from ours by a fixed permutation of the axes and a shift of the
origin along the approach only, so with their approach axis ``a`` and our ``z``:

    T_frame,tcp = T_frame,g [[M, s a], [0, 1]],  i.e.  R_tcp = R_g M,  p_tcp = p_g + s z_tcp,

and back ``R_g = R_tcp M^T``, ``p_g = p_tcp - s z_tcp``. ``M`` (our axes written in their frame,
entries 0 and +-1, so the product is exact) and the offset ``s`` (metres, from their origin to our
TCP along the approach) are, per convention (facts read off each project's own code, at the
commits named; only the facts are used):

* ``graspgen`` (NVlabs/GraspGen @ a56d518, ``docs/GRIPPER_DESCRIPTION.md``,
  ``grasp_gen/robot.py`` ``get_canonical_gripper_control_points``, ``grasp_gen/models/action_decoder.py``
  ``build_6d_grasp``): ``z`` approach, ``x`` closing (``y = z x x``); origin at the hand's base link
  (the Robotiq URDF's root link, ``grasp_frame: base_frame`` in ``config/grippers/robotiq_2f_85.yaml``;
  the Panda's ``hand.stl`` origin, i.e. the ``panda_hand`` frame, fingers at z = 0.0584 in
  ``config/grippers/franka_panda.py``), which is the flange when the hand is mounted without coupling;
  the YAML's ``depth`` is base to TCP (the 2F-85's contact points sit at z = 0.130324; the
  file's version d08305b also gives it as ``depth: 0.130324``). Our
  ``y = x_g``, ``x = -y_g``: ``M = Rz(-90 deg)``; ``s = gripper.tcp_offset``. GraspGen's Panda
  ``depth`` 0.10527 is the tip of its control points, 1.9 mm past Franka's TCP (0.1034): the
  conversion keeps the base (flange) pose, so our TCP stays Franka's.
* ``anygrasp`` (graspnet/graspnetAPI @ bd6783c, ``graspnetAPI/grasp.py`` ``Grasp``,
  ``graspnetAPI/utils/utils.py`` ``plot_gripper_pro_max``, ``graspnetAPI/utils/eval_utils.py``
  ``collision_detection``, ``graspnetAPI/utils/rotation.py`` ``batch_viewpoint_params_to_matrix``;
  AnyGrasp returns graspnetAPI ``GraspGroup`` s, graspnet/anygrasp_sdk ``grasp_detection/demo.py``):
  rotation columns ``x`` approach, ``y`` closing (the width direction), ``z = x x y``. The
  translation is the grasp point on the object, *not* at the fingertips: the fingers' inner faces
  run from ``x = -depth_base`` (0.02 m, the palm's face) to ``x = depth`` (the fingertips), at
  ``y = +-width/2``, ``depth`` being each grasp's own (0.01-0.04 m in GraspNet's labels). The
  maintainers' advice (graspnet/graspnet-baseline issue #62) is to line up the fingertips' centre,
  ``t + depth x``, with the real hand's: our ``z = x_g``, ``y = y_g``, ``x = -z_g``:
  ``M = Ry(90 deg)``; ``s = depth - gripper.finger_tip``. The default depth is 0.02 m, the one
  graspnetAPI gives a grasp that has none (``RectGrasp.to_grasp``).
* ``contact_graspnet`` (NVlabs/contact_graspnet @ 7217060, ``contact_graspnet/contact_graspnet.py``
  ``build_6d_grasp``, ``contact_graspnet/mesh_utils.py`` ``PandaGripper``,
  ``gripper_control_points/panda_gripper_coords.yml``): Panda frame with ``z`` approach and ``x``
  closing (``x`` = the baseline direction from the predicted contact towards the other finger,
  ``y = z x x``); origin at the gripper base (``hand.stl``, the ``panda_hand`` frame on the flange;
  fingers mounted at z = 0.0584); the grasp centre, midway between the finger pads, is
  ``gripper_depth`` = 0.1034 m along ``z`` (pads' centres at ``(+-0.0399, 0, 0.1034)``, tips at
  z = 0.112204). ``M = Rz(-90 deg)``; ``s = gripper.tcp_offset`` (0.1034 for the Panda: exact).
* ``gpd`` (atenpas/gpd @ 6327f20, ``include/gpd/candidate/hand.h``, ``src/gpd/candidate/hand.cpp``
  ``calculateGraspPositions``, ``src/gpd/candidate/finger_hand.cpp``, ``src/gpd/candidate/hand_set.cpp``,
  ``cfg/hand_geometry.cfg``): orientation columns ``approach``, ``binormal``, ``axis``
  (``axis = approach x binormal``); the fingers are spaced along the binormal (the lateral axis), so
  it is the closing direction; ``position`` is the bottom centre of the hand: the base of the
  fingers (the palm's face), midway between them; the fingertips are ``hand_depth`` in front of
  it (``top = bottom + hand_depth``). Our ``z`` = approach, ``y`` = binormal, ``x = -axis``:
  ``M = Ry(90 deg)``; ``s = gripper.finger_depth`` (GPD's ``hand_depth`` for the same hand is
  ``finger_depth + finger_tip``, 0.045 m for the Panda; GPD's default config has 0.06).
* ``screwgrasp``: ``M = I``, ``s = 0``.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError, InvalidTransformError
from screwmetric.geometry.se3 import ROTATION_TOLERANCE, validate_transform
from service.planner.gripper import Gripper

Array = NDArray[np.float64]

GraspConvention = Literal["screwgrasp", "graspgen", "anygrasp", "contact_graspnet", "gpd"]
#: The conventions :func:`tcp_from_convention` knows, in the order of :data:`GraspConvention`.
GRASP_CONVENTIONS: tuple[GraspConvention, ...] = ("screwgrasp", "graspgen", "anygrasp", "contact_graspnet", "gpd")

#: graspnetAPI's depth for a grasp that has none (``RectGrasp.to_grasp``), metres.
ANYGRASP_DEFAULT_DEPTH = 0.02

#: Approach along their z, closing along their x: our (x, y, z) = (-y, x, z), a -90 deg turn about z.
_Z_APPROACH_X_CLOSING = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
#: Approach along their x, closing along their y: our (x, y, z) = (-z, y, x), a +90 deg turn about y.
_X_APPROACH_Y_CLOSING = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


class _Rule(NamedTuple):
    """One convention: our TCP axes in its frame, and whether a per-grasp depth enters the offset."""

    axes: Array  # (3, 3): column k is our axis k in the convention's frame
    takes_depth: bool


_RULES: dict[str, _Rule] = {
    "screwgrasp": _Rule(np.eye(3), False),
    "graspgen": _Rule(_Z_APPROACH_X_CLOSING, False),
    "anygrasp": _Rule(_X_APPROACH_Y_CLOSING, True),
    "contact_graspnet": _Rule(_Z_APPROACH_X_CLOSING, False),
    "gpd": _Rule(_X_APPROACH_Y_CLOSING, False),
}


def approach_offset(convention: str, gripper: Gripper, depth: Array | None = None) -> Array:
    """Distance ``s`` from the convention's origin to our TCP along the approach (metres).

    Args:
        convention: One of :data:`GRASP_CONVENTIONS`.
        gripper: The hand (its ``tcp_offset``, ``finger_tip`` or ``finger_depth``).
        depth: ``anygrasp`` only: each grasp's depth, shape () or (K,); ``None`` is
            :data:`ANYGRASP_DEFAULT_DEPTH`.

    Returns:
        Shape () or (K,): ``0`` (screwgrasp); ``tcp_offset`` (graspgen, contact_graspnet: base
        to TCP); ``depth - finger_tip`` (anygrasp: their fingertips are ``depth`` past the grasp
        point, ours ``finger_tip`` past the TCP); ``finger_depth`` (gpd: palm face to TCP).

    Raises:
        InvalidInputError: an unknown convention (``field: convention``).
    """
    name = _rule(convention)[0]
    if name == "graspgen" or name == "contact_graspnet":
        return np.asarray(gripper.tcp_offset, dtype=np.float64)
    if name == "anygrasp":
        d = np.asarray(ANYGRASP_DEFAULT_DEPTH if depth is None else depth, dtype=np.float64)
        return np.asarray(d - gripper.finger_tip, dtype=np.float64)
    if name == "gpd":
        return np.asarray(gripper.finger_depth, dtype=np.float64)
    return np.asarray(0.0)


def tcp_from_convention(
    poses: ArrayLike,
    convention: str,
    gripper: Gripper,
    *,
    depth: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Grasps in a named convention as ``T_frame,tcp`` in ours.

        R_tcp = R_g M,    p_tcp = p_g + s z_tcp    (z_tcp = R_tcp e_z, the approach)

    with ``M`` and ``s`` of the convention (module docstring, :func:`approach_offset`).

    Args:
        poses: ``T_frame,grasp`` in the named convention, shape (K, 4, 4) or (4, 4); metres.
        convention: One of :data:`GRASP_CONVENTIONS`.
        gripper: The hand the grasps are for; the offsets are its own lengths.
        depth: Per-grasp depth (metres), shape (K,) or a scalar, for the conventions that carry
            one (``anygrasp``: graspnetAPI's ``Grasp.depth``); ``None`` is that convention's
            default (0.02 m). Refused for the others.

    Returns:
        ``T_frame,tcp``, shape (K, 4, 4), or (4, 4) when given one (4, 4) pose.

    Raises:
        InvalidInputError: an unknown convention (``field: convention``); poses that are not
            rigid transforms (``field: grasps``); a bad or unexpected ``depth`` (``field: depth``).
    """
    return _convert(poses, convention, gripper, depth, forward=True)


def convention_from_tcp(
    poses_tcp: ArrayLike,
    convention: str,
    gripper: Gripper,
    *,
    depth: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Our ``T_frame,tcp`` as grasps in a named convention: the inverse of :func:`tcp_from_convention`.

        R_g = R_tcp M^T,    p_g = p_tcp - s z_tcp

    Args:
        poses_tcp: ``T_frame,tcp``, shape (K, 4, 4) or (4, 4); metres.
        convention: One of :data:`GRASP_CONVENTIONS`.
        gripper: The hand.
        depth: As for :func:`tcp_from_convention`: the depth each returned ``anygrasp`` grasp is
            to carry (shape (K,) or scalar; ``None`` = 0.02 m).

    Returns:
        ``T_frame,grasp`` in the convention, shape (K, 4, 4), or (4, 4) for one (4, 4) pose.

    Raises:
        InvalidInputError: as :func:`tcp_from_convention`.
    """
    return _convert(poses_tcp, convention, gripper, depth, forward=False)


def _convert(poses: ArrayLike, convention: str, gripper: Gripper, depth: ArrayLike | None, *, forward: bool) -> Array:
    name, rule = _rule(convention)
    batch, single = _as_rigid_batch(poses)
    d = _depths(depth, name, rule, len(batch))
    s = approach_offset(name, gripper, d)
    out = np.zeros_like(batch)
    out[:, 3, 3] = 1.0
    if forward:
        out[:, :3, :3] = batch[:, :3, :3] @ rule.axes
        out[:, :3, 3] = batch[:, :3, 3] + s[..., None] * out[:, :3, 2]
    else:
        out[:, :3, :3] = batch[:, :3, :3] @ rule.axes.T
        out[:, :3, 3] = batch[:, :3, 3] - s[..., None] * batch[:, :3, 2]
    return out[0] if single else out


def _rule(convention: str) -> tuple[str, _Rule]:
    rule = _RULES.get(convention) if isinstance(convention, str) else None
    if rule is None:
        raise InvalidInputError(
            f"unknown grasp convention {convention!r}; use one of {', '.join(GRASP_CONVENTIONS)}",
            field="convention",
        )
    return convention, rule


def _depths(depth: ArrayLike | None, name: str, rule: _Rule, k: int) -> Array | None:
    """The per-grasp depths, shape () or (K,), or ``None`` (the default) where none was given."""
    if depth is None:
        return None
    if not rule.takes_depth:
        takes = [n for n, r in _RULES.items() if r.takes_depth]
        raise InvalidInputError(
            f"convention {name!r} carries no per-grasp depth (only {', '.join(takes)} does); leave depth out",
            field="depth",
        )
    try:
        d = np.asarray(depth, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"depth must be numbers in metres: {exc}", field="depth") from exc
    if d.ndim > 1 or (d.ndim == 1 and d.shape[0] != k):
        raise InvalidInputError(f"depth must be a scalar or one per grasp ({k},), got shape {d.shape}", field="depth")
    if not np.all(np.isfinite(d)):
        raise InvalidInputError("depth must be finite", field="depth")
    return d


def _as_rigid_batch(poses: ArrayLike) -> tuple[Array, bool]:
    """Poses as a (K, 4, 4) float array, and whether one (4, 4) pose was given.

    Checked as :func:`screwmetric.geometry.se3.validate_transform` checks one (finite,
    ``R^T R = I`` to :data:`~screwmetric.geometry.se3.ROTATION_TOLERANCE`, ``det R = +1``, bottom
    row ``[0, 0, 0, 1]``), all at once; the first bad pose is then handed to it for the message.

    Raises:
        InvalidInputError: ``field: grasps``.
    """
    try:
        t = np.asarray(poses, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"grasps must be 4x4 matrices of numbers: {exc}", field="grasps") from exc
    single = t.shape == (4, 4)
    if not single and (t.ndim != 3 or t.shape[1:] != (4, 4)):
        raise InvalidInputError(f"grasps must have shape (K, 4, 4) or (4, 4), got {t.shape}", field="grasps")
    batch = t.reshape(-1, 4, 4)
    rot = batch[:, :3, :3]
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.all(np.isfinite(batch), axis=(1, 2))
        rtr = np.swapaxes(rot, 1, 2) @ rot
        orthonormal = np.all(np.isclose(rtr, np.eye(3), atol=ROTATION_TOLERANCE), axis=(1, 2))
        proper = np.linalg.det(np.where(finite[:, None, None], rot, 0.0)) > 0.0
        bottom = np.all(np.isclose(batch[:, 3], [0.0, 0.0, 0.0, 1.0], atol=ROTATION_TOLERANCE), axis=1)
    bad = np.flatnonzero(~(finite & orthonormal & proper & bottom))
    if bad.size:
        i = int(bad[0])
        where = "grasps" if single else f"grasps[{i}]"
        try:
            validate_transform(batch[i], field=where)
        except InvalidTransformError as exc:
            count = "" if single else f" ({bad.size} of {len(batch)} poses are bad)"
            raise InvalidTransformError(exc.message + count, field="grasps") from exc
        raise InvalidTransformError(f"{where} is not a rigid transform", field="grasps")
    return batch, single
