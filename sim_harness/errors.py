"""Errors of the PyBullet harness, in the project's one hierarchy (:mod:`screwmetric.errors`)."""

from __future__ import annotations

from screwmetric.errors import InvalidInputError, ScrewGraspError


class SimulationError(ScrewGraspError):
    """The simulation could not do what was asked (a harness fault, not a bad request)."""

    code = "simulation_error"


class UnknownObjectError(InvalidInputError):
    """An object name is not in :data:`sim_harness.objects.CATALOGUE`."""

    code = "unknown_object"


class NoObjectError(SimulationError):
    """An operation needs an object in the scene and none is spawned."""

    code = "no_object"


class UnreachablePoseError(SimulationError):
    """Inverse kinematics found no joint angles that put the TCP at the requested pose."""

    code = "unreachable_pose"


class EmptyCloudError(SimulationError):
    """The camera saw no pixel of the object in any view."""

    code = "empty_cloud"
