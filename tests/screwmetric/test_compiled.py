"""The compiled kernels' cache (screwmetric.compiled): a cached kernel never outlives a callee's edit."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

INNER = """
from screwmetric.compiled import compiled


@compiled
def inner(x):
    return x + {step}
"""

OUTER = """
from screwmetric.compiled import compiled
from kernels.inner import inner


@compiled
def outer(x):
    return 2.0 * inner(x)


@compiled
def alone(x):
    return x - 1.0
"""


def _run(package: Path, cache_dir: Path | None) -> float:
    """``outer(1.0)`` in a fresh interpreter, loading what the cache holds."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = os.pathsep.join([str(package), str(ROOT)])
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    code = "from kernels.outer import outer, alone; print(outer(1.0) + 0.0 * alone(1.0))"
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120, check=True
    )
    return float(done.stdout.strip())


@pytest.mark.parametrize("cache", ["in_tree", "NUMBA_CACHE_DIR"])
def test_a_kernel_calling_another_modules_kernel_is_recompiled_when_the_callee_changes(tmp_path, cache):
    """The oracle is the source: ``outer(1) = 2 (1 + step)``, 4 with ``step = 1``, 6 after the edit to 2.

    numba checks a cached kernel against its own file only; without the digest of the callee's
    file in the cache's path the second run loads the first run's ``outer`` and answers 4.
    """
    package = tmp_path / "src"
    (package / "kernels").mkdir(parents=True)
    (package / "kernels" / "__init__.py").write_text("")
    (package / "kernels" / "outer.py").write_text(textwrap.dedent(OUTER))
    cache_dir = tmp_path / "cache" if cache == "NUMBA_CACHE_DIR" else None
    (package / "kernels" / "inner.py").write_text(textwrap.dedent(INNER.format(step="1.0")))
    assert _run(package, cache_dir) == 4.0
    assert _run(package, cache_dir) == 4.0  # from the cache
    where = cache_dir if cache_dir is not None else package / "kernels" / "__pycache__"
    assert list(where.rglob("outer.outer-*.nbi")) and list(where.rglob("outer.alone-*.nbi"))  # both were cached
    (package / "kernels" / "inner.py").write_text(textwrap.dedent(INNER.format(step="2.0")))
    assert _run(package, cache_dir) == 6.0
