"""How many plans one service process runs at once; the others wait their turn, first come first served.

A plan is CPU work in Python, numpy, numba and torch, and holds the GIL for most of it. Run 16 at
once in one process (what 16 open connections do to a thread pool) and they share one core by
GIL hand-offs: each takes 16 times as long, the hand-offs cost CPU of their own, and which
thread gets the GIL next is not first come first served, so a few requests wait far longer than
the rest. :class:`PlanSlots` admits ``slots`` plans at a time (``ServiceSettings.plan_concurrency``)
and hands a freed slot to the request that has waited longest. Every transport of a process
shares one count: HTTP waits on the event loop (:meth:`PlanSlots.hold_async`: a waiting request
holds no thread), gRPC in its handler thread (:meth:`PlanSlots.hold`). Parking the waiting HTTP
requests in pool threads instead cost 1-4 ms of CPU a plan under load (docs/service.md).
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections import deque
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import asynccontextmanager, contextmanager
from dataclasses import dataclass

from screwmetric.errors import RequestTimeoutError

#: Plans one process runs at once by default. Under the 32-client load of docs/service.md, in
#: alternating runs, one plan at a time gave the most plans a second and the shortest tail, two
#: nearly as good, no limit the longest tail by far.
DEFAULT_PLAN_CONCURRENCY = 1


@dataclass(frozen=True)
class Admission:
    """A granted slot: how long the request waited for it, ms."""

    waited_ms: float


def _resolve(future: asyncio.Future[None]) -> None:
    if not future.done():
        future.set_result(None)


class _Turn:
    """One waiter: ``granted`` is set under the slots' lock when a slot is handed to it."""

    def __init__(self, wake: threading.Event | tuple[asyncio.AbstractEventLoop, asyncio.Future[None]]) -> None:
        self.wake = wake
        self.granted = False

    def grant(self) -> None:
        self.granted = True
        if isinstance(self.wake, threading.Event):
            self.wake.set()
        else:
            loop, future = self.wake
            loop.call_soon_threadsafe(_resolve, future)


class PlanSlots:
    """A first-come-first-served counting semaphore with a deadline on the wait, for threads and coroutines.

    A released slot goes straight to the oldest waiter (no barging: a request that arrives just as
    a slot frees does not overtake one that was already waiting).
    """

    def __init__(self, slots: int) -> None:
        """Admit ``slots`` holders at once (at least 1)."""
        if slots < 1:
            raise ValueError(f"slots must be at least 1, got {slots}")
        self.slots = slots
        self._free = slots
        self._lock = threading.Lock()
        self._waiting: deque[_Turn] = deque()

    @property
    def waiting(self) -> int:
        """Requests waiting for a slot now."""
        with self._lock:
            return len(self._waiting)

    @contextmanager
    def hold(self, deadline: float) -> Iterator[Admission]:
        """Hold a slot for the ``with`` block, waiting in this thread until ``deadline`` (``time.monotonic()``) at most.

        Raises:
            RequestTimeoutError: no slot came free before ``deadline``.
        """
        start = time.monotonic()
        turn = self._take_or_queue(lambda: threading.Event())
        if turn is not None:
            assert isinstance(turn.wake, threading.Event)
            turn.wake.wait(max(0.0, deadline - time.monotonic()))
            self._settle(turn)
        try:
            yield Admission((time.monotonic() - start) * 1e3)
        finally:
            self._release()

    @asynccontextmanager
    async def hold_async(self, deadline: float) -> AsyncIterator[Admission]:
        """:meth:`hold` for a coroutine: it waits on its event loop, holding no thread.

        Raises:
            RequestTimeoutError: no slot came free before ``deadline``.
        """
        start = time.monotonic()
        loop = asyncio.get_running_loop()
        turn = self._take_or_queue(lambda: (loop, loop.create_future()))
        if turn is not None:
            assert not isinstance(turn.wake, threading.Event)
            try:
                await asyncio.wait_for(asyncio.shield(turn.wake[1]), max(0.0, deadline - time.monotonic()))
            except TimeoutError:
                pass
            except asyncio.CancelledError:  # the request went away: give back a slot it was handed
                if self._abandon(turn):
                    self._release()
                raise
            self._settle(turn)
        try:
            yield Admission((time.monotonic() - start) * 1e3)
        finally:
            self._release()

    def _take_or_queue(
        self, wake: Callable[[], threading.Event | tuple[asyncio.AbstractEventLoop, asyncio.Future[None]]]
    ) -> _Turn | None:
        """Take a free slot (``None``: taken) or queue a turn and return it."""
        with self._lock:
            if self._free and not self._waiting:
                self._free -= 1
                return None
            turn = _Turn(wake())
            self._waiting.append(turn)
            return turn

    def _abandon(self, turn: _Turn) -> bool:
        """Leave the queue; True when a slot had already been handed over (the caller then owns it)."""
        with self._lock:
            if turn.granted:
                return True
            self._waiting.remove(turn)
            return False

    def _settle(self, turn: _Turn) -> None:
        """After the wait: the slot is ours, or the deadline passed and the turn leaves the queue."""
        if self._abandon(turn):
            return
        raise RequestTimeoutError(
            f"no plan slot came free before the request's deadline ({self.slots} plans run at once in a "
            "process); retry later, or add workers"
        )

    def _release(self) -> None:
        with self._lock:
            if self._waiting:
                self._waiting.popleft().grant()  # the slot passes to the oldest waiter
            else:
                self._free += 1
