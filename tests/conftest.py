"""Shared fixtures: paths to the real data in ../shared/data and seeded generators."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def _shared_data() -> Path:
    override = os.environ.get("SCREWGRASP_SHARED_DATA")
    return Path(override) if override else REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def real_clouds_dir() -> Path:
    """``shared/data/real_clouds`` beside the checkout (CI lays a copy there); required in CI."""
    path = _shared_data() / "real_clouds"
    if not path.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"real clouds not found at {path}; set SCREWGRASP_SHARED_DATA")
        pytest.skip(f"real clouds not found at {path} (set SCREWGRASP_SHARED_DATA)")
    return path


@pytest.fixture()
def rng() -> np.random.Generator:
    """A generator with a fixed seed."""
    return np.random.default_rng(12345)
