"""Rerun recordings (.rrd) of a plan: what the planner saw and chose (docs/rerun.md).

Entities, all in the request frame under ``world/``:

* ``world/cloud`` -- the cloud, coloured by score (blue low -> yellow -> red high, grey: no score);
* ``world/region`` -- the ideal grasping region (the points at or above the threshold);
* ``world/bbox`` -- the bounding box;
* ``world/faces/{k}`` -- each candidate pair of contact faces (two thin boxes);
* ``world/grid/{k}`` -- the occupied cell centres of that pair, coloured by cell score;
* ``world/screw`` -- the task screw: a line through the box and an arrow along ``l``;
* ``world/env`` -- the environment contacts (points) and their normals (arrows);
* ``world/poses/{rank}`` -- each pose as a frame: ``axes`` (x red, y green, z blue) and ``hand``
  (the palm and finger boxes at the pose's opening);
* ``world/pregrasp/{rank}`` -- each pose's pre-grasp position.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.screw import Screw
from screwmetric.geometry.se3 import quaternion_from_rotation
from service.planner.gripper import hand_boxes
from service.planner.types import PlanOptions, PlanResult

Array = NDArray[np.float64]


def score_colors(scores: Array) -> NDArray[np.uint8]:
    """RGB per score in [0, 1] (blue -> yellow -> red); NaN or -inf scores are grey, shape (N, 3)."""
    s = np.clip(np.nan_to_num(scores, nan=-1.0, neginf=-1.0), -1.0, 1.0)
    rgb = np.stack([np.clip(2 * s, 0, 1), np.clip(2 - 2 * np.abs(2 * s - 1) - 1, 0, 1), np.clip(1 - 2 * s, 0, 1)], 1)
    rgb[s < 0] = 0.6
    return (255 * rgb).astype(np.uint8)


def write_plan_recording(
    path: str | Path, points: Array, screw: Screw, options: PlanOptions, result: PlanResult
) -> Path:
    """Write a Rerun recording of one plan.

    Args:
        path: Destination ``.rrd`` file.
        points: The request's cloud, shape (N, 3), request frame.
        screw: The task screw, request frame.
        options: The options the plan used (environment contacts, gripper).
        result: The plan.

    Returns:
        The path written.
    """
    import rerun as rr

    out = Path(path)
    if out.suffix != ".rrd":
        raise InvalidInputError(f"rerun output must end in .rrd, got {out.name}", field="rerun")
    rec = rr.RecordingStream("screwgrasp", send_properties=False)
    rec.save(str(out))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/cloud", rr.Points3D(points, colors=score_colors(result.point_scores), radii=0.0015))
    region = result.region_indices
    rec.log("world/region", rr.Points3D(points[region], colors=[0, 255, 0], radii=0.002))
    box = result.bounding_box
    quat = quaternion_from_rotation(box.rotation)
    rec.log(
        "world/bbox",
        rr.Boxes3D(centers=[box.center], half_sizes=[box.extents / 2], quaternions=[rr.Quaternion(xyzw=quat)]),
    )
    for faces in result.contact_faces:
        frame = faces.frame
        fq = rr.Quaternion(xyzw=quaternion_from_rotation(frame.rotation))
        half = np.array([frame.extents[0] / 2, 0.001, frame.extents[2] / 2])
        centres = [frame.center + s * frame.rotation[:, 1] * frame.extents[1] / 2 for s in (-1.0, 1.0)]
        rec.log(
            f"world/faces/{faces.index}",
            rr.Boxes3D(centers=centres, half_sizes=[half, half], quaternions=[fq, fq], colors=[[80, 160, 255]]),
        )
        cells = (result.grid.faces == faces.index) & result.grid.occupied
        if cells.any():
            rec.log(
                f"world/grid/{faces.index}",
                rr.Points3D(result.grid.center[cells], colors=score_colors(result.grid.score[cells]), radii=0.003),
            )
    on_line = np.cross(screw.l, screw.m)  # the axis point nearest the origin
    foot = on_line + ((box.center - on_line) @ screw.l) * screw.l  # ... and nearest the box centre
    span = float(np.linalg.norm(box.extents))
    rec.log(
        "world/screw/line", rr.LineStrips3D([[foot - span * screw.l, foot + span * screw.l]], colors=[[255, 0, 255]])
    )
    rec.log(
        "world/screw/direction", rr.Arrows3D(origins=[foot], vectors=[0.5 * span * screw.l], colors=[[255, 0, 255]])
    )
    if options.env_contacts:
        env_p = np.array([e.point for e in options.env_contacts])
        env_n = np.array([e.normal for e in options.env_contacts])
        rec.log("world/env/points", rr.Points3D(env_p, colors=[255, 255, 255], radii=0.004))
        rec.log("world/env/normals", rr.Arrows3D(origins=env_p, vectors=0.03 * env_n, colors=[[255, 255, 255]]))
    for pose in result.poses:
        entity = f"world/poses/{pose.rank}"
        rot, pos = pose.matrix[:3, :3], pose.matrix[:3, 3]
        rec.log(entity, rr.Transform3D(translation=pos, quaternion=rr.Quaternion(xyzw=quaternion_from_rotation(rot))))
        rec.log(
            f"{entity}/axes",
            rr.Arrows3D(
                vectors=0.04 * np.eye(3), colors=[[255, 0, 0], [0, 255, 0], [0, 0, 255]], labels=[f"#{pose.rank}"]
            ),
        )
        boxes = hand_boxes(options.gripper, pose.width)
        rec.log(
            f"{entity}/hand",
            rr.Boxes3D(
                centers=[(b.lo + b.hi) / 2 for b in boxes],
                half_sizes=[(b.hi - b.lo) / 2 for b in boxes],
                colors=[[200, 200, 200]],
            ),
        )
        rec.log(
            f"world/pregrasp/{pose.rank}", rr.Points3D([pose.pregrasp_matrix[:3, 3]], colors=[0, 255, 255], radii=0.004)
        )
    rec.flush()
    return out
