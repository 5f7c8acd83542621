"""The worker's documents between their wire schemas and its domain types (trials, evaluations)."""

from __future__ import annotations

from typing import Any

from service.cloud_convert import cloud_to_domain
from service.convert import plan_params_to_domain, single_screw
from service.worker.schemas import ErrorOut, EvaluationOut, FgeOut, TrialIn
from service.worker.store import Evaluation
from service.worker.trial import Trial


def trial_to_domain(trial: TrialIn) -> Trial:
    """The decoded :class:`~service.worker.trial.Trial` of a trial document."""
    task, options = plan_params_to_domain(trial.plan)
    return Trial(
        trial_id=trial.trial_id,
        object=trial.object,
        task=trial.task,
        seed=trial.seed,
        source=trial.source,
        points=cloud_to_domain(trial.cloud),
        frame_id=trial.plan.frame_id,
        screw=single_screw(task),
        options=options,
        response=trial.response,
        meta=dict(trial.meta),
    )


def evaluation_to_body(evaluation: Evaluation) -> dict[str, Any]:
    """The ``GET /v1/evaluations/{id}`` body (an :class:`~service.worker.schemas.EvaluationOut`)."""
    return EvaluationOut(
        id=evaluation.id,
        status=evaluation.status,
        trial_id=evaluation.trial_id,
        object=evaluation.object,
        task=evaluation.task,
        k=evaluation.k,
        m=evaluation.m,
        backend=evaluation.backend,
        submitted_at=evaluation.submitted_at,
        finished_at=evaluation.finished_at,
        result=None if evaluation.result is None else FgeOut.model_validate(evaluation.result),
        error=None if evaluation.error is None else ErrorOut.model_validate(evaluation.error),
    ).model_dump(mode="json")
