"""What a full garbage collection costs a ready service process, with its start-up heap frozen and not.

    .venv/bin/python bench/gc_pause.py [--repeats 5]

Loads the service's state as ``screwgrasp serve`` does (the network, the warm-up plan) but without
its :func:`~service.state.freeze_heap`, times ``gc.collect()`` (a full, generation-2 collection:
what Python runs now and then on whatever thread is allocating, a plan's), then freezes the heap
and times it again. Medians of ``--repeats`` collections each; JSON on stdout.
"""

from __future__ import annotations

import argparse
import gc
import json
import time

import service.state as state_module
from models.names import DEFAULT_MODEL
from service.state import ServiceState


def median_collect_ms(repeats: int) -> float:
    """The median wall time of ``repeats`` full collections, ms."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        gc.collect()
        times.append((time.perf_counter() - start) * 1e3)
    return sorted(times)[len(times) // 2]


def main() -> None:
    """Load, time, freeze, time, print."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    freeze = state_module.freeze_heap
    state_module.freeze_heap = lambda: 0  # load as the service does, but leave the heap unfrozen
    state = ServiceState()
    state.load(DEFAULT_MODEL)
    state_module.freeze_heap = freeze
    tracked = len(gc.get_objects())
    unfrozen = median_collect_ms(args.repeats)
    frozen_count = freeze()
    frozen = median_collect_ms(args.repeats)
    print(
        json.dumps(
            {
                "tracked_objects": tracked,
                "frozen_objects": frozen_count,
                "full_collection_ms": {"unfrozen": round(unfrozen, 2), "frozen": round(frozen, 2)},
                "repeats": args.repeats,
            }
        )
    )


if __name__ == "__main__":
    main()
