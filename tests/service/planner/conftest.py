"""Fixtures of the planner tests: a synthetic box scene and the shipped network as scorer."""

from __future__ import annotations

import os

import pytest

from models.names import DEFAULT_MODEL
from screwmetric.geometry.synthetic import BoxScene, box_scene
from service.planner.pipeline import network_scorer
from service.planner.scoring import NetworkScorer


@pytest.fixture(scope="session")
def scorer() -> NetworkScorer:
    return network_scorer(os.environ.get("SCREWGRASP_TEST_MODEL", DEFAULT_MODEL))


@pytest.fixture(scope="session")
def scene() -> BoxScene:
    return box_scene()
