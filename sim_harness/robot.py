"""The simulated Franka Panda: one robot composed of its joints, kinematics, motions, gripper and collisions.

Each concern lives in its own module and adds its methods to the joints of
:class:`~sim_harness.joints.PandaJoints` (lookup by name, state, teleporting, the TCP pose):

* :mod:`sim_harness.kinematics`: inverse kinematics of the TCP (``ik_solution``, ``ik``);
* :mod:`sim_harness.trajectories`: joint-space and straight Cartesian motions and following a
  list of TCP poses (``move_joints``, ``move_to_pose``, ``move_linear``, ``follow_poses``);
* :mod:`sim_harness.gripper`: the coupled fingers (``open_gripper``, ``close_gripper``,
  ``finger_contacts``);
* :mod:`sim_harness.collisions`: links near other bodies (``collisions``).

The frames, the TCP offset, the opening and home are in :mod:`sim_harness.panda`.
"""

from __future__ import annotations

from sim_harness.gripper import PandaGripper
from sim_harness.scene import Scene
from sim_harness.trajectories import PandaTrajectories


class PandaRobot(PandaTrajectories, PandaGripper):
    """The Panda of a :class:`Scene`, with every method of the modules above.

    Its attributes (the body, the joint and link indices, the arm's limits) are those of
    :class:`~sim_harness.joints.PandaJoints`.
    """

    def __init__(self, scene: Scene) -> None:
        """Look the joints up by name, set the finger friction and coupling, and go home."""
        super().__init__(scene)
        self.reset_home()
