"""What a simulated study runs (:class:`StudyConfig`): objects, screws, tasks, sensor, re-rank."""

from __future__ import annotations

from dataclasses import dataclass

from screwmetric.errors import InvalidInputError

#: The single executed tasks (:mod:`sim_harness.tasks`).
EXECUTED_TASKS = ("pivot", "pour", "screw")


@dataclass(frozen=True)
class StudyConfig:
    """What a study runs.

    Attributes:
        objects: Objects for the random-screw protocol (40 in the paper's).
        screws: Random screws per object (10 in the paper's).
        tasks: Which of ``random``, ``pivot``, ``pour``, ``screw``, the loaded tasks
            (:data:`~sim_harness.loaded_tasks.LOADED_TASKS`) and the sequences
            (:data:`~sim_harness.sequences.SEQUENCE_TASKS`) to run.
        task_trials: Executed trials per executed, loaded or sequence task.
        seed: Seed of placements and screws.
        views: Camera viewpoints per capture (1 to 3).
        voxel: Voxel edge of the decimation of the cloud sent to the service (one measured point
            per voxel), metres.
        baseline: Also execute the task-agnostic baselines on every executed trial (the centre one;
            on loaded tasks the top-down one too).
        execute_random: Execute the random-screw trials as well (a lift and a 60 degree turn).
        max_poses: Poses asked of the service for our grasp.
        sensor: Depth sensor model of the captures, ``d415`` or ``ideal``.
        rerank: The plans' exact re-rank (the service's ``rerank`` option); ``None`` leaves the
            service's default.
    """

    objects: int = 40
    screws: int = 10
    tasks: tuple[str, ...] = ("random", "pivot", "pour", "screw")
    task_trials: int = 20
    seed: int = 0
    views: int = 3
    voxel: float = 0.003
    baseline: bool = True
    execute_random: bool = False
    max_poses: int = 50
    sensor: str = "d415"
    rerank: int | None = None

    def __post_init__(self) -> None:
        from sim_harness.loaded_tasks import LOADED_TASKS
        from sim_harness.sequences import SEQUENCE_TASKS

        known = ("random", *EXECUTED_TASKS, *LOADED_TASKS, *SEQUENCE_TASKS)
        unknown = [t for t in self.tasks if t not in known]
        if unknown:
            raise InvalidInputError(
                f"unknown task {', '.join(map(repr, unknown))}; use some of {', '.join(known)}", field="tasks"
            )
