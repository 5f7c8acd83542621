"""Compiled loops: numba's ``njit`` with the project's settings, typed for mypy.

A few steps of the planner are loops over every point whose numpy form takes dozens of whole-array
passes and temporaries each (a voxel neighbourhood count, a per-cell order statistic, an integral
volume); the plan's latency is mostly such fixed costs (docs/planner.md). numba compiles the loop
itself to machine code. Every kernel is compiled once per machine (``cache=True`` keeps the code
beside its module, or under ``NUMBA_CACHE_DIR``) and releases the GIL (``nogil=True``), so the
service's request threads run kernels side by side. Each kernel sits in the module of its concept,
next to the function that calls it, and is tested against the numpy form it replaced or an
independent count.

**A kernel that calls another module's kernel is cached by both sources.** numba checks a cached
kernel against the content of its own file only, and a kernel's machine code includes the kernels
it calls: edit a kernel in ``contacts.py`` and the cached ``finger_closing.py`` kernel that calls it
would load unchanged, running the old rule (it did: in the development checkout, whose cache
predated the change, ``/v1/score``'s finger closing kept the layer anchor that ``contacts.py`` had
replaced the day before, while a fresh clone compiled the new one). So :func:`compiled` caches
such a kernel in a directory named by a digest of its own file and of every kernel it calls from
another module (theirs in turn, :func:`source_digest`): a changed callee is a new directory, and
the kernel compiles afresh. Kernels that call none keep numba's own cache and check.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
from numba.core import config as _numba_config
from numba.core.registry import CPUDispatcher
from numpy.typing import NDArray

F = TypeVar("F", bound=Callable[..., Any])

#: numba's settings (their attributes are set from the environment at import, untyped).
numba_config: Any = _numba_config
#: The directory (under ``__pycache__`` or ``NUMBA_CACHE_DIR``) of kernels cached by their callees too.
LINKED_CACHE = "linked"


def _called_names(code: types.CodeType) -> set[str]:
    """Every global or attribute name ``code`` and the code nested in it refer to."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _called_names(const)
    return names


def _foreign_callees(fn: Callable[..., Any]) -> list[Any]:
    """The compiled kernels of other modules that ``fn`` refers to (by name, or as ``module.name``)."""
    names = _called_names(fn.__code__)
    found: dict[int, Any] = {}
    for name in names:
        value = fn.__globals__.get(name)
        candidates = [value]
        if isinstance(value, types.ModuleType):
            candidates = [getattr(value, other, None) for other in names]
        for target in candidates:
            if isinstance(target, CPUDispatcher) and target.py_func.__module__ != fn.__module__:
                found[id(target)] = target
    return list(found.values())


def source_digest(fn: Callable[..., Any]) -> str:
    """SHA-256 of ``fn``'s source file and of the digests of the other modules' kernels it calls.

    What a cached kernel's machine code depends on: its own module (numba's check) and, through
    inlined and linked calls, its callees' modules, recursively.
    """
    digest = hashlib.sha256()
    with open(inspect.getfile(fn), "rb") as source:
        digest.update(source.read())
    for callee in sorted(_foreign_callees(fn), key=lambda d: (d.py_func.__module__, d.py_func.__qualname__)):
        digest.update(source_digest(callee.py_func).encode())
    return digest.hexdigest()


def compiled(fn: F) -> F:
    """``numba.njit(cache=True, nogil=True)``: ``fn`` compiled on its first call (nopython mode).

    A kernel that calls another module's kernels is cached under ``linked/<digest>`` of the cache
    root (``NUMBA_CACHE_DIR``, else the module's ``__pycache__``), its :func:`source_digest`
    (module docstring).
    """
    if not _foreign_callees(fn):
        return cast(F, numba.njit(cache=True, nogil=True)(fn))
    saved = numba_config.CACHE_DIR
    root = saved or os.path.join(os.path.dirname(inspect.getfile(fn)), "__pycache__")
    numba_config.CACHE_DIR = os.path.join(root, LINKED_CACHE, source_digest(fn)[:20])  # read as the cache is set up
    try:
        return cast(F, numba.njit(cache=True, nogil=True)(fn))
    finally:
        numba_config.CACHE_DIR = saved


def columns(array: NDArray[Any], *which: int) -> tuple[NDArray[Any], ...]:
    """Columns of an (N, K) array as contiguous 1-D arrays, the kernels' arguments (all when none named).

    A column-major array (the planner's clouds, :func:`~screwmetric.geometry.cloud.validate_points`)
    gives views, no copies.
    """
    picked = which or tuple(range(array.shape[1]))
    return tuple(np.ascontiguousarray(array[:, k]) for k in picked)
