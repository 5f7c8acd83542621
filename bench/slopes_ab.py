"""The measured surface's slopes: the compiled pass against the numpy form it replaced, in one process.

Times ``contacts_and_slopes`` on the region of ``screwgrasp bench plan``'s cloud (20,000 points, 1 mm
noise, 2 % strays) with the compiled ``_slopes`` and with the numpy form the tests keep as its oracle
(``tests/service/planner/test_contacts.py``), in alternating rounds. Run from the repository root:
``.venv/bin/python bench/slopes_ab.py [--rounds 3] [--calls 500]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def per_call_ms(fn: Callable[[], Any], calls: int) -> float:
    """Mean wall time of ``fn()`` over ``calls`` calls after one warm-up call, ms."""
    fn()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls * 1e3


def main() -> None:
    """Print both forms' time per call, round by round."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--calls", type=int, default=500)
    args = parser.parse_args()
    import torch

    import service.planner.contacts as contacts
    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.faces import prepare, score_cells
    from service.planner.pipeline import network_scorer
    from service.planner.types import PlanOptions

    sys.path.insert(0, "tests/service/planner")
    from test_contacts import numpy_slopes  # the oracle the tests compare the kernel with

    torch.set_num_threads(1)
    scene = sensor_scene(extents=(0.16, 0.06, 0.21), n=20000, noise=0.001, outliers=0.02)
    opts = PlanOptions(env_contacts=scene.truth.env)
    setup = prepare(scene.points, scene.truth.screw, opts)
    fp = setup.faces[0].scored(score_cells(setup, network_scorer())[0])
    face = fp.face_cloud(setup.cloud.noise)
    region = np.argwhere(fp.occupied & (fp.scores >= opts.threshold * fp.scores[fp.occupied].max()))
    compiled = contacts._slopes

    def numpy_form(y: Any, near_rows: Any, centres: Any, ci: Any, cj: Any, px: float, pz: float) -> Any:
        return numpy_slopes(y, near_rows, centres, np.stack([ci, cj], axis=1), px, pz)

    print(f"{region.shape[0]} region cells in {np.unique(region[:, 1]).shape[0]} rows")
    for _ in range(args.rounds):
        contacts._slopes = numpy_form
        before = per_call_ms(lambda: contacts.contacts_and_slopes(face, region), args.calls)
        contacts._slopes = compiled
        after = per_call_ms(lambda: contacts.contacts_and_slopes(face, region), args.calls)
        print(f"contacts_and_slopes: numpy form {before:.3f} ms, compiled {after:.3f} ms")


if __name__ == "__main__":
    main()
