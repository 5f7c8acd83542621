"""The warm-up compiles every kernel a request may take, so no request waits for numba."""

import json
import subprocess
import sys

#: Kernels called only from other compiled kernels: numba compiles them into their callers, and
#: their own dispatchers stay empty.
CALLED_FROM_KERNELS = {
    "screwmetric.geometry.edges._density_profile",
    "screwmetric.geometry.voxels._occupied",
    "screwmetric.geometry.voxels._neighbours",
    "screwmetric.geometry.voxels._sizes",
    "service.planner.contacts.anchor_rank",
    "service.planner.contacts.outer_surface",
    "service.planner.contacts._layer_surface",
    "service.planner.slopes._lean",
}

_SCRIPT = """
import importlib, json, pkgutil
import numba.core.registry
import screwmetric, service.planner
from service.planner.pipeline import warm_up

warm_up()
found = {}
for pkg in (screwmetric, service.planner):
    for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.__module__ == module.__name__:
                found[module.__name__ + "." + name] = bool(obj.signatures)
print(json.dumps(found))
"""


def test_the_warm_up_compiles_every_kernel_a_plan_or_a_score_takes():
    # a fresh process: in this one, earlier tests have compiled the kernels already
    run = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, check=True, timeout=300)
    compiled = json.loads(run.stdout.strip().splitlines()[-1])
    assert compiled.keys() >= CALLED_FROM_KERNELS  # the list names real kernels
    cold = {name for name, done in compiled.items() if not done} - CALLED_FROM_KERNELS
    assert not cold, f"the warm-up leaves these for the first request to compile: {sorted(cold)}"
    for kernel in ("voxels._compact_counts", "voxels._dense_counts", "finger_closing._close_sides"):
        assert any(name.endswith(kernel) and done for name, done in compiled.items())
