"""Compiled loops: numba's ``njit`` with the project's settings, typed for mypy.

A few steps of the planner are loops over every point whose numpy form takes dozens of whole-array
passes and temporaries each (a voxel neighbourhood count, a per-cell order statistic, an integral
volume); the plan's latency is mostly such fixed costs (docs/planner.md). numba compiles the loop
itself to machine code. Every kernel is compiled once per machine (``cache=True`` keeps the code
beside its module, or under ``NUMBA_CACHE_DIR``) and releases the GIL (``nogil=True``), so the
service's request threads run kernels side by side. Each kernel sits in the module of its concept,
next to the function that calls it, and is tested against the numpy form it replaced or an
independent count.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
from numpy.typing import NDArray

F = TypeVar("F", bound=Callable[..., Any])


def compiled(fn: F) -> F:
    """``numba.njit(cache=True, nogil=True)``: ``fn`` compiled on its first call (nopython mode)."""
    return cast(F, numba.njit(cache=True, nogil=True)(fn))


def columns(array: NDArray[Any], *which: int) -> tuple[NDArray[Any], ...]:
    """Columns of an (N, K) array as contiguous 1-D arrays, the kernels' arguments (all when none named).

    A column-major array (the planner's clouds, :func:`~screwmetric.geometry.cloud.validate_points`)
    gives views, no copies.
    """
    picked = which or tuple(range(array.shape[1]))
    return tuple(np.ascontiguousarray(array[:, k]) for k in picked)
