"""The service's lifetime state: loading, readiness, and the start-up heap left to no collection."""

import gc

import pytest

from models.names import DEFAULT_MODEL
from screwmetric.errors import NotReadyError
from service.state import ServiceState


def test_a_ready_service_leaves_its_start_up_heap_to_no_collection():
    state = ServiceState()
    with pytest.raises(NotReadyError):
        state.require_ready()
    state.load(DEFAULT_MODEL)
    assert state.require_ready() is state
    # Frozen (gc.freeze): no collection walks the network or the scorer again; what a collection
    # walks is only what came after.
    walked = {id(obj) for obj in gc.get_objects()}
    assert state.scorer is not None
    assert id(state.scorer) not in walked
    assert id(state.scorer.model.module) not in walked
    assert gc.get_freeze_count() > len(walked)
