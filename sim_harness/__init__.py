"""The PyBullet harness: eye-in-hand camera and Panda client of the service.

Layer: reaches the service only through the client library, never by importing :mod:`service`.

Physical layer (pure PyBullet and numpy, see ``docs/harness.md``): :mod:`sim_harness.objects`
(the object catalogue), :mod:`sim_harness.scene` (world, table, Panda, one object),
:mod:`sim_harness.camera` (the eye-in-hand RGB-D camera and partial clouds),
:mod:`sim_harness.robot` (IK, motions, gripper), :mod:`sim_harness.motion` (screw motions) and
:mod:`sim_harness.errors`.
"""
