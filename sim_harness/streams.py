"""A study trial's random streams: each trial draws from its own, seeded by the study's seed and its id.

Before, one generator per study served every trial's placement and sensor noise, and one per robot
every IK restart, so what a trial drew depended on what ran before it: a pose tried deeper down the
ranking took more IK restarts, and every later trial's camera (moved by IK), noise and placement
moved with it. Two trees of the planner then saw different clouds from the trial after their first
different plan on, and their runs could not be compared trial by trial. Seeded by the trial, a
trial's scene and capture are the same in every run of that seed, whatever the planner, the tasks
or the arms that ran before it (but for what PyBullet's solver carries from step to step).
"""

from __future__ import annotations

import zlib

import numpy as np

#: The third word of each of a trial's stream seeds: placements, the sensor, the IK's restarts (the
#: re-rank arms' sampler seeds its own from the seed and the trial's key alone).
PLACEMENT_STREAM, SENSOR_STREAM, IK_STREAM = 1, 415, 7


def trial_key(trial_id: str) -> int:
    """A trial id as a 32-bit word (CRC-32: stable across processes, unlike ``hash``)."""
    return zlib.crc32(trial_id.encode())


def trial_streams(seed: int, trial_id: str) -> tuple[np.random.Generator, np.random.Generator]:
    """The placement and sensor generators of trial ``trial_id`` in a study of ``seed``.

    Seeded ``[seed, trial_key(trial_id), stream]``: the same trial gets the same draws in every run
    of that seed, and the sensor's draws are a stream of their own, so the placements and screws of
    a seed are the same whatever the sensor.
    """
    key = trial_key(trial_id)
    return (
        np.random.default_rng([seed, key, PLACEMENT_STREAM]),
        np.random.default_rng([seed, key, SENSOR_STREAM]),
    )


def ik_seed(seed: int, trial_id: str) -> list[int]:
    """The seed of trial ``trial_id``'s IK restarts (``PandaKinematics.reseed``): ``[seed, key, IK_STREAM]``."""
    return [seed, trial_key(trial_id), IK_STREAM]
