"""The PyBullet harness: eye-in-hand camera and Panda client of the service.

Layer: reaches the service only through the client library, never by importing :mod:`service`.

Physical layer (pure PyBullet and numpy, see ``docs/harness.md``): :mod:`sim_harness.objects`
(the object catalogue), :mod:`sim_harness.scene` (world, table, Panda, one object),
:mod:`sim_harness.camera` (the RGB-D camera: rendering and deprojection),
:mod:`sim_harness.sensor` (the depth sensor models, ``d415`` and ``ideal``),
:mod:`sim_harness.capture` (the hand mount, viewpoints and the object's partial cloud),
:mod:`sim_harness.ground_truth` (the object's true box, for task specification),
:mod:`sim_harness.robot` (the Panda, composed of :mod:`~sim_harness.panda` constants,
:mod:`~sim_harness.joints`, :mod:`~sim_harness.kinematics`, :mod:`~sim_harness.trajectories`,
:mod:`~sim_harness.gripper` and :mod:`~sim_harness.collisions`), :mod:`sim_harness.motion` (screw
motions) and
:mod:`sim_harness.errors`.
"""
