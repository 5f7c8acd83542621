"""What the service holds for its lifetime: the loaded network (as a scorer) and readiness."""

from __future__ import annotations

import gc
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from models.registry import load_model
from screwmetric.errors import NotReadyError
from service.admission import DEFAULT_PLAN_CONCURRENCY, PlanSlots
from service.planner.scoring import NetworkScorer


def freeze_heap() -> int:
    """Put every object alive now in the garbage collector's permanent generation (``gc.freeze``).

    After start-up (the imports, the network, the warm-up) a process holds some 355,000
    long-lived objects, and each full collection walks them all: 165-230 ms on this project's
    2-core host (``bench/gc_pause.py``), falling on whichever plan is running when the collector's
    counters decide. Frozen,
    they are never walked again (nor freed: they live as long as the process); collections see only
    what requests create, which the planner frees as it goes. Python's docs suggest the same for a
    server's start-up heap.

    Returns:
        The number of objects frozen.
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


@dataclass
class ServiceState:
    """The planner's shared resources, created once per process.

    Attributes:
        scorer: The network scorer every plan uses.
        card: The model card of the loaded weights.
        ready: True once the network is loaded and warmed up.
        started: Start time (``time.time()``).
        plan_slots: How many plans run at once in this process; the rest wait in turn
            (``ServiceSettings.plan_concurrency``, set by the app).
    """

    scorer: NetworkScorer | None = None
    card: dict[str, Any] = field(default_factory=dict)
    ready: bool = False
    started: float = field(default_factory=time.time)
    plan_slots: PlanSlots = field(default_factory=lambda: PlanSlots(DEFAULT_PLAN_CONCURRENCY), repr=False)
    on_ready: list[Callable[[], None]] = field(default_factory=list, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def require_ready(self) -> ServiceState:
        """This state, once the network is loaded.

        Raises:
            NotReadyError: still loading (every transport answers it the same way).
        """
        if not self.ready:
            raise NotReadyError("the service is still loading its network; retry in a moment (see /readyz)")
        return self

    def load(self, model: str, torch_threads: int = 1) -> None:
        """Load ``model`` (checksum verified), warm it and the planner up, then mark the state ready.

        The warm-up plans a synthetic scene once (:func:`~service.planner.pipeline.warm_up`): the
        network's first calls allocate, and the planner's compiled loops are built or loaded. Then
        the start-up heap is frozen (:func:`freeze_heap`).
        """
        import torch

        from service.planner.pipeline import warm_up

        torch.set_num_threads(torch_threads)
        with self._lock:
            loaded = load_model(model)
            loaded.score(np.zeros((512, 12), dtype=np.float32))  # first calls allocate; do them now
            scorer = NetworkScorer(loaded)
            warm_up(scorer)
            self.scorer = scorer
            self.card = {k: v for k, v in loaded.card.items() if k != "curve"}
            freeze_heap()  # the start-up heap, walked by no collection from now on
            self.ready = True
        for callback in self.on_ready:
            callback()
