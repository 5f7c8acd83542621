"""The simulated world: floor, table, a fixed Franka Panda and one object at a time.

Layout (all in the robot base frame, which is the world frame: z up, metres):

* The Panda's base (``panda_link0``) is at the origin, standing on the table top, facing +x.
* The table is a box whose top surface is at ``z = TABLE_TOP_Z = 0.0``; it spans
  ``x`` in [-0.30, 0.90] and ``y`` in [-0.60, 0.60] and reaches down to the floor
  (``plane.urdf``) at ``z = -TABLE_THICKNESS = -0.70``.
* Objects are spawned resting on the table top, by default at ``(x, y) = DEFAULT_OBJECT_XY =
  (0.55, 0.0)``; the comfortable reach for top and side grasps is about x in [0.40, 0.70],
  y in [-0.25, 0.25].

Each :class:`Scene` owns its own PyBullet client (``p.DIRECT``) and passes ``physicsClientId`` on
every call, so several scenes can live in one process. The EGL renderer plugin is loaded before
any body (segmentation masks need that); when it cannot be loaded the scene falls back to
PyBullet's TinyRenderer and says so in :attr:`Scene.renderer`. Only one scene per process holds
the EGL plugin at a time: two plugin instances share their visual shapes (a body of one scene is
drawn with the shape of the body with the same id in the other) and unloading one crashes the
other, so a scene created while another holds EGL uses TinyRenderer.
"""

from __future__ import annotations

import os
import pkgutil
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from types import TracebackType
from typing import Literal

import numpy as np
import pybullet as p
import pybullet_data
from numpy.typing import NDArray

from screwmetric.geometry.se3 import matrix_from_pose
from sim_harness.errors import NoObjectError, SimulationError
from sim_harness.loads import ObjectLoad
from sim_harness.objects import ObjectSpec

Matrix = NDArray[np.float64]
RendererName = Literal["egl", "tiny"]

#: z of the table's top surface in the base frame, metres.
TABLE_TOP_Z = 0.0
#: Table top extents: x from TABLE_X[0] to TABLE_X[1], y from TABLE_Y[0] to TABLE_Y[1], metres.
TABLE_X = (-0.30, 0.90)
TABLE_Y = (-0.60, 0.60)
#: Table height above the floor, metres (the floor plane is at ``TABLE_TOP_Z - TABLE_THICKNESS``).
TABLE_THICKNESS = 0.70
#: Coulomb friction of the table top (PyBullet multiplies it with the object's coefficient).
TABLE_FRICTION = 1.0
#: Where objects go by default, (x, y) in the base frame, metres.
DEFAULT_OBJECT_XY = (0.55, 0.0)
#: Physics time step, seconds.
TIME_STEP = 1.0 / 240.0
#: Gravity along z, m/s^2.
GRAVITY = -9.81
#: Steps a new object is left to settle on the table (1 s at 240 Hz).
SETTLE_STEPS = 240
#: Gap left under an object when it is dropped onto the table, metres.
DROP_GAP = 0.001


@contextmanager
def native_output_silenced() -> Iterator[None]:
    """Send what PyBullet's C code prints to stdout (EGL and OpenGL banners) to /dev/null meanwhile.

    The file descriptor 1 itself is redirected, since the prints bypass ``sys.stdout``; Python's
    own buffered output is flushed first so that nothing is lost or reordered.
    """
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout to redirect
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class Scene:
    """A PyBullet world with the table, the Panda and at most one object.

    Use as a context manager (``with Scene() as scene: ...``) or call :meth:`close`.

    Attributes:
        client: The PyBullet physics client id.
        renderer: ``"egl"`` (EGL plugin, hardware OpenGL path) or ``"tiny"`` (TinyRenderer).
        renderer_note: Why the scene uses TinyRenderer (empty when it uses EGL).
        renderer_flag: The ``renderer=`` value to pass to ``p.getCameraImage``.
        robot_id: Body id of the Panda.
        table_id: Body id of the table.
        plane_id: Body id of the floor.
        time_step: Physics step, seconds.
        object_id: Body id of the spawned object, or ``None``.
        object_spec: Catalogue entry of the spawned object, or ``None``.
    """

    #: Client id of the live scene that holds the EGL plugin, if any.
    _egl_holder: int | None = None

    def __init__(self, *, use_egl: bool = True, time_step: float = TIME_STEP) -> None:
        """Connect a DIRECT client and build the world.

        Args:
            use_egl: Try the EGL renderer plugin (falls back to TinyRenderer if it fails or if
                another live scene holds it).
            time_step: Physics step, seconds.
        """
        self.client: int = p.connect(p.DIRECT)
        if self.client < 0:
            raise SimulationError("could not connect a PyBullet DIRECT client; check the pybullet install")
        self._plugin: int = -1
        self.renderer: RendererName = "tiny"
        self.renderer_note = "TinyRenderer requested (use_egl=False)"
        if use_egl and Scene._egl_holder is not None:
            self.renderer_note = f"client {Scene._egl_holder} holds the EGL plugin; one per process"
        elif use_egl:
            self._plugin = self._load_egl()
            if self._plugin >= 0:
                self.renderer = "egl"
                self.renderer_note = ""
                Scene._egl_holder = self.client
            else:
                self.renderer_note = "the eglRenderer plugin could not be loaded"
        self.renderer_flag: int = p.ER_BULLET_HARDWARE_OPENGL if self.renderer == "egl" else p.ER_TINY_RENDERER
        self.time_step = time_step
        cid = self.client
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        p.setGravity(0.0, 0.0, GRAVITY, physicsClientId=cid)
        p.setTimeStep(time_step, physicsClientId=cid)
        p.setPhysicsEngineParameter(numSolverIterations=150, physicsClientId=cid)
        floor_z = TABLE_TOP_Z - TABLE_THICKNESS
        self.plane_id: int = p.loadURDF("plane.urdf", [0.0, 0.0, floor_z], physicsClientId=cid)
        self.table_id: int = self._make_table()
        self.robot_id: int = p.loadURDF(
            "franka_panda/panda.urdf",
            [0.0, 0.0, TABLE_TOP_Z],
            [0.0, 0.0, 0.0, 1.0],
            useFixedBase=True,
            physicsClientId=cid,
        )
        self.object_id: int | None = None
        self.object_spec: ObjectSpec | None = None
        self._closed = False
        #: What the object carries and the task does to it (:mod:`sim_harness.loads`), if anything.
        self.object_load: ObjectLoad | None = None
        self._load_engaged = False

    def _load_egl(self) -> int:
        loader = pkgutil.get_loader("eglRenderer")
        if loader is None:
            return -1
        path = loader.get_filename()  # type: ignore[attr-defined]
        try:
            with native_output_silenced():
                plugin = int(p.loadPlugin(path, "_eglRendererPlugin", physicsClientId=self.client))
        except p.error:
            return -1
        return plugin

    def _make_table(self) -> int:
        cid = self.client
        half = [
            0.5 * (TABLE_X[1] - TABLE_X[0]),
            0.5 * (TABLE_Y[1] - TABLE_Y[0]),
            0.5 * TABLE_THICKNESS,
        ]
        centre = [0.5 * (TABLE_X[0] + TABLE_X[1]), 0.5 * (TABLE_Y[0] + TABLE_Y[1]), TABLE_TOP_Z - half[2]]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.62, 0.5, 0.38, 1.0], physicsClientId=cid)
        table = int(
            p.createMultiBody(
                baseMass=0.0,
                baseCollisionShapeIndex=col,
                baseVisualShapeIndex=vis,
                basePosition=centre,
                physicsClientId=cid,
            )
        )
        p.changeDynamics(table, -1, lateralFriction=TABLE_FRICTION, physicsClientId=cid)
        return table

    # -- lifetime ---------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._plugin >= 0:
            with native_output_silenced():
                p.unloadPlugin(self._plugin, physicsClientId=self.client)
            Scene._egl_holder = None
        p.disconnect(physicsClientId=self.client)

    def __enter__(self) -> Scene:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # -- world ------------------------------------------------------------------------------

    @property
    def table_height(self) -> float:
        """Height (z) of the table top surface in the base frame, metres."""
        return TABLE_TOP_Z

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps of :attr:`time_step` seconds (applying :attr:`object_load`)."""
        for _ in range(n):
            if self.object_load is not None and self.object_id is not None:
                pose = self.object_pose()
                self.object_load.apply(self.client, self.object_id, pose, engaged=self._load_engaged)
            p.stepSimulation(physicsClientId=self.client)

    @contextmanager
    def engaged_load(self) -> Iterator[None]:
        """Within this block the object's task wrench acts (:class:`~sim_harness.loads.ObjectLoad`)."""
        self._load_engaged = True
        try:
            yield
        finally:
            self._load_engaged = False

    def save_state(self) -> int:
        """Snapshot the whole world in memory; returns an id for :meth:`restore_state`."""
        return int(p.saveState(physicsClientId=self.client))

    def restore_state(self, state_id: int) -> None:
        """Go back to a snapshot of :meth:`save_state` (same bodies must exist)."""
        p.restoreState(stateId=state_id, physicsClientId=self.client)

    # -- the object -------------------------------------------------------------------------

    def spawn(
        self,
        spec: ObjectSpec,
        position_xy: tuple[float, float] = DEFAULT_OBJECT_XY,
        yaw: float = 0.0,
        *,
        settle_steps: int = SETTLE_STEPS,
    ) -> int:
        """Put an object on the table top (replacing any previous one) and let it settle.

        Args:
            spec: The catalogue entry.
            position_xy: Where its bounding-box centre goes, ``(x, y)`` in the base frame, metres.
            yaw: Rotation about the vertical, radians (0: the object's x along the base's x).
            settle_steps: Physics steps to let it come to rest.

        Returns:
            The object's PyBullet body id (also in :attr:`object_id`).
        """
        self.remove_object()
        cid = self.client
        _, orientation = p.multiplyTransforms(
            [0.0, 0.0, 0.0],
            p.getQuaternionFromEuler([0.0, 0.0, yaw]),
            [0.0, 0.0, 0.0],
            p.getQuaternionFromEuler(list(spec.base_rpy)),
        )
        far = [position_xy[0], position_xy[1], TABLE_TOP_Z + 1.0]
        body = self._create_body(spec, far, orientation)
        lo, hi = p.getAABB(body, -1, physicsClientId=cid)
        base_pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=cid)
        # Shift so that the bounding box is centred on position_xy and rests on the table.
        target_centre = np.array([position_xy[0], position_xy[1]])
        shift_xy = target_centre - 0.5 * (np.array(lo[:2]) + np.array(hi[:2]))
        shift_z = TABLE_TOP_Z + DROP_GAP - lo[2]
        new_pos = [base_pos[0] + shift_xy[0], base_pos[1] + shift_xy[1], base_pos[2] + shift_z]
        p.resetBasePositionAndOrientation(body, new_pos, orientation, physicsClientId=cid)
        self.object_id = body
        self.object_spec = spec
        self.step(settle_steps)
        return body

    def _create_body(self, spec: ObjectSpec, position: list[float], orientation: tuple[float, ...]) -> int:
        cid = self.client
        if spec.kind == "urdf":
            if spec.urdf is None:
                raise SimulationError(f"object {spec.name!r} is a URDF object without a urdf path; fix the catalogue")
            body = int(p.loadURDF(spec.urdf, position, orientation, globalScaling=spec.scale, physicsClientId=cid))
            old_mass, _, inertia = p.getDynamicsInfo(body, -1, physicsClientId=cid)[:3]
            ratio = spec.mass / old_mass if old_mass > 0 else 1.0
            p.changeDynamics(
                body,
                -1,
                mass=spec.mass,
                localInertiaDiagonal=[ratio * float(v) for v in inertia],
                physicsClientId=cid,
            )
        else:
            if spec.kind == "box":
                half = [0.5 * s for s in spec.size]
                col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
                vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=spec.rgba, physicsClientId=cid)
            else:
                radius, height = spec.size
                col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=cid)
                vis = p.createVisualShape(
                    p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=spec.rgba, physicsClientId=cid
                )
            body = int(
                p.createMultiBody(
                    baseMass=spec.mass,
                    baseCollisionShapeIndex=col,
                    baseVisualShapeIndex=vis,
                    basePosition=position,
                    baseOrientation=orientation,
                    physicsClientId=cid,
                )
            )
        p.changeDynamics(
            body,
            -1,
            lateralFriction=spec.lateral_friction,
            spinningFriction=spec.spinning_friction,
            rollingFriction=spec.rolling_friction,
            restitution=0.0,
            physicsClientId=cid,
        )
        return body

    def remove_object(self) -> None:
        """Remove the spawned object, if any."""
        if self.object_id is not None:
            p.removeBody(self.object_id, physicsClientId=self.client)
        self.object_id = None
        self.object_spec = None
        self.object_load = None

    def require_object(self) -> int:
        """The spawned object's body id.

        Raises:
            NoObjectError: nothing is spawned.
        """
        if self.object_id is None:
            raise NoObjectError("no object in the scene; call Scene.spawn(spec) first")
        return self.object_id

    def object_pose(self) -> Matrix:
        """``T_base,object`` of the spawned object's base frame, shape (4, 4).

        For primitives that frame is the geometric centre with the resting frame's axes; for URDF
        models it is PyBullet's base inertial frame (the model's centre of mass).
        """
        pos, orn = p.getBasePositionAndOrientation(self.require_object(), physicsClientId=self.client)
        return matrix_from_pose(np.asarray(pos), np.asarray(orn))

    def object_aabb(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World-axis-aligned bounding box of the object, ``(lo, hi)`` each shape (3,), metres."""
        lo, hi = p.getAABB(self.require_object(), -1, physicsClientId=self.client)
        return np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)

    def object_velocity(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Linear (m/s) and angular (rad/s) velocity of the object, each shape (3,), base frame."""
        lin, ang = p.getBaseVelocity(self.require_object(), physicsClientId=self.client)
        return np.asarray(lin, dtype=np.float64), np.asarray(ang, dtype=np.float64)
