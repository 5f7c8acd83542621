"""What a simulated study runs (:class:`StudyConfig`): objects (in their order), screws, tasks, sensor, arms."""

from __future__ import annotations

from dataclasses import dataclass

from screwmetric.errors import InvalidInputError
from sim_harness.objects import CATALOGUE, ObjectSpec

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
        arms: The arms executed on every executed trial, some of
            :data:`~sim_harness.rescore_arms.ARMS` (``ours`` among them: it always runs); ``None``
            runs today's: ours and the centre baseline, and the top-down one on loaded tasks.
        object_kinds: Choose the executed and loaded tasks' objects by kind (some of ``box``,
            ``cylinder``, ``urdf``): every object of those kinds of the task's size
            (:func:`~sim_harness.rescore_arms.sized_for`); ``None``: today's eligibility.
        turn_segments: Our executed grasp's plan (and the re-rank arm's ``score``) is sent the
            task's turn as this many equal segments (the request's ``screws``,
            :func:`~sim_harness.sequences.turn_request`), so that the service scores the grasp
            along the turn, gravity turned in the object's frame; 0 sends the bare screw, scored
            where the turn starts (the behaviour before 2026-12-21). The baselines' plans always
            send the bare screw; so do the random-screw trials, which FGE scores at the start.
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
    arms: tuple[str, ...] | None = None
    object_kinds: tuple[str, ...] | None = None
    turn_segments: int = 1

    def __post_init__(self) -> None:
        from sim_harness.loaded_tasks import LOADED_TASKS
        from sim_harness.rescore_arms import ARMS, OBJECT_KINDS
        from sim_harness.sequences import SEQUENCE_TASKS

        for name, given, allowed in (("arms", self.arms, ARMS), ("object_kinds", self.object_kinds, OBJECT_KINDS)):
            wrong = [a for a in given or () if a not in allowed]
            if wrong or (given is not None and not given):
                raise InvalidInputError(
                    f"unknown {name} {', '.join(map(repr, wrong)) or '(none given)'}; use some of {', '.join(allowed)}",
                    field=name,
                )
        if self.turn_segments < 0:
            message = f"turn_segments must be at least 0, got {self.turn_segments}"
            raise InvalidInputError(message, field="turn_segments")
        if self.arms is not None and "ours" not in self.arms:
            raise InvalidInputError("ours always runs: name it among the arms (e.g. ours,antipodal)", field="arms")

        known = ("random", *EXECUTED_TASKS, *LOADED_TASKS, *SEQUENCE_TASKS)
        unknown = [t for t in self.tasks if t not in known]
        if unknown:
            raise InvalidInputError(
                f"unknown task {', '.join(map(repr, unknown))}; use some of {', '.join(known)}", field="tasks"
            )


def study_objects(n: int | None = None) -> list[ObjectSpec]:
    """The first ``n`` objects of the catalogue, boxes, cylinders and models interleaved."""
    groups = [[o for o in CATALOGUE if o.kind == kind] for kind in ("box", "cylinder", "urdf")]
    order: list[ObjectSpec] = []
    while any(groups):
        for g in groups:
            if g:
                order.append(g.pop(0))
    return order[: len(order) if n is None else n]
