"""Plan slots: at most ``slots`` holders, first come first served, the wait bounded by the deadline."""

from __future__ import annotations

import asyncio
import threading
import time

import numpy as np
import pytest

from screwmetric.errors import RequestTimeoutError
from screwmetric.geometry.synthetic import box_scene
from service.admission import PlanSlots
from service.settings import ServiceSettings
from service.state import ServiceState


def _wait_until(predicate, timeout: float = 5.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError("condition not reached")
        time.sleep(0.001)


def test_waiters_get_the_slot_in_the_order_they_came():
    slots = PlanSlots(1)
    order: list[int] = []
    threads = []
    with slots.hold(time.monotonic() + 5):
        for i in range(6):

            def wait_turn(i: int = i) -> None:
                with slots.hold(time.monotonic() + 5):
                    order.append(i)
                    time.sleep(0.002)  # a newcomer arriving now must not overtake the queue

            threads.append(threading.Thread(target=wait_turn))
            threads[-1].start()
            _wait_until(lambda i=i: slots.waiting == i + 1)  # thread i is queued before i + 1 starts
    for t in threads:
        t.join()
    assert order == list(range(6))
    assert slots.waiting == 0


def test_a_freed_slot_goes_to_the_waiter_not_to_a_newcomer():
    slots = PlanSlots(1)
    got = threading.Event()

    def waiter() -> None:
        with slots.hold(time.monotonic() + 5):
            got.set()
            time.sleep(0.05)

    thread = threading.Thread(target=waiter)
    with slots.hold(time.monotonic() + 5):
        thread.start()
        _wait_until(lambda: slots.waiting == 1)
    # Released: a semaphore that lets the caller barge would give the slot straight back here.
    with pytest.raises(RequestTimeoutError), slots.hold(time.monotonic()):
        pass
    thread.join()
    assert got.is_set()


def test_no_more_than_slots_holders_at_once():
    slots = PlanSlots(2)
    lock, inside, most = threading.Lock(), [0], [0]

    def work() -> None:
        with slots.hold(time.monotonic() + 10):
            with lock:
                inside[0] += 1
                most[0] = max(most[0], inside[0])
            time.sleep(0.01)
            with lock:
                inside[0] -= 1

    threads = [threading.Thread(target=work) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert most[0] == 2  # two ran together, never three


def test_a_wait_past_the_deadline_fails_and_leaves_the_queue():
    slots = PlanSlots(1)
    with slots.hold(time.monotonic() + 5):
        start = time.monotonic()
        with pytest.raises(RequestTimeoutError, match="no plan slot"), slots.hold(start + 0.05):
            pass
        assert time.monotonic() - start >= 0.05
        assert slots.waiting == 0
    with slots.hold(time.monotonic()):  # free again: taken at once, even with no time left to wait
        pass


def test_slots_must_be_at_least_one():
    with pytest.raises(ValueError, match="at least 1"):
        PlanSlots(0)


def test_coroutines_and_threads_share_the_slots_in_arrival_order():
    slots = PlanSlots(1)
    order: list[str] = []

    async def scenario() -> None:
        async def coroutine_turn(name: str) -> None:
            async with slots.hold_async(time.monotonic() + 5) as admitted:
                order.append(name)
                assert admitted.waited_ms > 0

        def thread_turn() -> None:
            with slots.hold(time.monotonic() + 5):
                order.append("thread")

        with slots.hold(time.monotonic() + 5):
            first = asyncio.ensure_future(coroutine_turn("coroutine 1"))
            await asyncio.sleep(0.01)
            thread = threading.Thread(target=thread_turn)
            thread.start()
            await asyncio.to_thread(_wait_until, lambda: slots.waiting == 2)
            second = asyncio.ensure_future(coroutine_turn("coroutine 2"))
            await asyncio.sleep(0.01)
            assert slots.waiting == 3
        await asyncio.gather(first, second)
        await asyncio.to_thread(thread.join)

    asyncio.run(scenario())
    assert order == ["coroutine 1", "thread", "coroutine 2"]


def test_a_coroutine_past_its_deadline_or_cancelled_leaves_the_queue():
    slots = PlanSlots(1)

    async def scenario() -> None:
        with slots.hold(time.monotonic() + 5):
            with pytest.raises(RequestTimeoutError):
                async with slots.hold_async(time.monotonic() + 0.03):
                    pass
            waiting = asyncio.ensure_future(slots.hold_async(time.monotonic() + 5).__aenter__())
            await asyncio.sleep(0.01)
            assert slots.waiting == 1
            waiting.cancel()
            with pytest.raises(asyncio.CancelledError):
                await waiting
            assert slots.waiting == 0
        async with slots.hold_async(time.monotonic()):  # every slot was given back
            pass

    asyncio.run(scenario())


def test_plans_over_http_wait_for_a_slot_and_report_the_wait(loaded_state: ServiceState):
    """Through the route: with the only slot held, a plan times out; held briefly, it reports the wait."""
    import httpx

    from tests.conftest import running_server

    scene = box_scene(n=3000, noise=0.001)
    axis, point = (",".join(str(float(v)) for v in vec) for vec in (scene.screw.l, scene.edge_mid))
    query = {"screw_axis": axis, "screw_point": point}
    body = np.ascontiguousarray(scene.points, dtype="<f4").tobytes()
    headers = {"content-type": "application/octet-stream"}
    # 2 s: the held slot outlasts it; a plan that waits 0.1 s, then plans 3,000 points, fits in it under load
    settings = ServiceSettings(plan_concurrency=1, request_timeout_s=2.0)
    with running_server(settings, loaded_state) as server, httpx.Client(base_url=server.url, timeout=30) as client:
        slots = loaded_state.plan_slots
        assert slots.slots == 1  # the setting reached the shared state
        with slots.hold(time.monotonic() + 5):
            late = client.post("/v1/plan", content=body, params=query, headers=headers)
        assert late.status_code == 504 and late.json()["error"]["code"] == "timeout"
        held, taken = 0.1, threading.Event()

        def hold_then_release() -> None:
            with slots.hold(time.monotonic() + 5):
                taken.set()
                time.sleep(held)

        holder = threading.Thread(target=hold_then_release)
        holder.start()
        taken.wait(5)
        answer = client.post("/v1/plan", content=body, params=query, headers=headers)
        holder.join()
    assert answer.status_code == 200 and answer.json()["poses"]
    assert answer.json()["timing_ms"]["queue"] >= held * 1e3 * 0.9  # it waited for the holder, and says so
