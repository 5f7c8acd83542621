"""Synthetic trial files and their single-trial FGE, shared by the worker's tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from screwgrasp_client.trials import write_trial

from models.names import DEFAULT_MODEL
from screwgrasp.benchmarks.trials import synthetic_trial
from service.planner.fge import fge_trial
from service.planner.pipeline import network_scorer
from service.worker.convert import trial_to_domain
from service.worker.schemas import TrialIn
from service.worker.tasks import RANDOM_DRAWS

N_TRIALS = 6


def make_trials(directory: Path, n: int = N_TRIALS, points: int = 1500) -> list[TrialIn]:
    """Write ``n`` seeded synthetic trials (pivots and random screws) into ``directory``."""
    trials = [synthetic_trial(i, seed=3, points=points, task="pivot" if i % 2 else "random") for i in range(n)]
    for t in trials:
        write_trial(directory / f"{t.trial_id}.json", t.model_dump(mode="json", exclude_none=True))
    return trials


def single_trial_fge(trial: TrialIn) -> dict[str, Any]:
    """The trial's FGE computed in this process by the single-trial function."""
    domain = trial_to_domain(trial)
    k, m = domain.k_m()
    return fge_trial(
        domain.points,
        domain.screw,
        domain.options,
        k=k,
        m=m,
        network=network_scorer(DEFAULT_MODEL),
        random_draws=RANDOM_DRAWS,
        seed=domain.seed,
    ).to_dict()


@pytest.fixture(scope="module")
def trials_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory of synthetic trial files."""
    directory = tmp_path_factory.mktemp("trials")
    make_trials(directory)
    return directory


@pytest.fixture(scope="module")
def expected(trials_dir: Path) -> dict[str, dict[str, Any]]:
    """trial_id -> single-trial FGE of every trial in ``trials_dir``."""
    from service.worker.trial import list_trials, read_trial

    return {t.trial_id: single_trial_fge(t) for t in map(read_trial, list_trials(trials_dir))}
