"""The FGE worker's unit of work and its warm-up."""

import gc

from models.names import DEFAULT_MODEL
from service.planner.pipeline import network_scorer
from service.worker.tasks import warm_worker


def test_a_warmed_worker_leaves_its_network_to_no_collection():
    gc.unfreeze()  # the cached network may have been frozen by another test's service start-up
    assert id(network_scorer(DEFAULT_MODEL)) in {id(obj) for obj in gc.get_objects()}
    name = warm_worker(DEFAULT_MODEL)
    assert ":" in name  # host:pid
    walked = {id(obj) for obj in gc.get_objects()}
    scorer = network_scorer(DEFAULT_MODEL)
    assert id(scorer) not in walked and id(scorer.model.module) not in walked
