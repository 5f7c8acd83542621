"""Harness fixtures: one scene with its Panda per test module, and TCP poses."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene

#: The hand pointing straight down, fingers closing along world y.
DOWN = np.diag([1.0, -1.0, -1.0])


def tcp(position: list[float], rotation: np.ndarray = DOWN) -> np.ndarray:
    """``T_base,TCP`` at ``position`` with ``rotation``, shape (4, 4)."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = position
    return t


@pytest.fixture(scope="module")
def world() -> Iterator[tuple[Scene, PandaRobot]]:
    with Scene() as scene:
        yield scene, PandaRobot(scene)


@pytest.fixture
def robot(world: tuple[Scene, PandaRobot]) -> PandaRobot:
    """The module's Panda at home, open, with no object in the scene."""
    scene, panda = world
    scene.remove_object()
    panda.reset_home()
    return panda
