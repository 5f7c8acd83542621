"""The re-rank arms: the service's order of the sampler's grasps, with a fake score client; the object sets."""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from screwgrasp_client import GraspServiceError
from typer.testing import CliRunner

from screwgrasp.cli import app
from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox
from sim_harness.antipodal import AntipodalSampler
from sim_harness.capture import PartialCloud
from sim_harness.execute import Outcome, first_feasible
from sim_harness.rescore_arms import (
    RescoreArms,
    ScoreClient,
    baseline_arms,
    scored_order,
    sized_for,
)
from sim_harness.study import StudyConfig, eligible, study_objects
from sim_harness.summary import TrialRecord, summarise, to_markdown
from sim_harness.tasks import Task, make_task


@dataclass(frozen=True)
class FakeScored:
    index: int
    rank: int
    graspable: bool
    score: float | None
    reason: str | None = None


@dataclass(frozen=True)
class FakeResult:
    candidates: list[FakeScored]
    timing_ms: dict[str, float] = field(default_factory=lambda: {"total": 1.0})


class FakeScoreClient:
    """Scores grasp k with ``scores[k]`` (or made-up ones), ranks by them, lists them shuffled."""

    def __init__(self, scores: dict[int, float] | None = None, error: GraspServiceError | None = None) -> None:
        self.scores = scores
        self.error = error
        self.calls: list[dict[str, Any]] = []

    def score(self, points: Any, grasps: Any, **options: Any) -> FakeResult:
        self.calls.append({"points": np.asarray(points), "grasps": np.asarray(grasps), **options})
        if self.error is not None:
            raise self.error
        k = len(grasps)
        scores = self.scores if self.scores is not None else {i: float((i * 37) % k) / k for i in range(k)}
        ranked = sorted(scores, key=lambda i: -scores[i])
        out = [FakeScored(i, r + 1, True, scores[i]) for r, i in enumerate(ranked)]
        np.random.default_rng(0).shuffle(out)  # the order of the list says nothing
        return FakeResult(out)


def _typed(client: FakeScoreClient) -> ScoreClient:
    return client  # mypy checks the fake against the Protocol


def test_the_scored_order_follows_the_ranks_then_the_unlisted_grasps_as_given():
    result = FakeResult(
        [
            FakeScored(2, 2, True, 0.5),
            FakeScored(4, 1, True, 1.0),
            FakeScored(0, 3, False, None, "collides"),
            FakeScored(9, 4, True, 0.1),  # no such grasp
        ]
    )
    assert scored_order(result, 5) == [4, 2, 0, 1, 3]


def _can_cloud() -> np.ndarray:
    rng = np.random.default_rng(0)
    angle = np.pi + rng.uniform(-2.4, 2.4, 2000)
    side = np.column_stack([0.55 + 0.033 * np.cos(angle), 0.033 * np.sin(angle), rng.uniform(0.0, 0.12, 2000)])
    return side


def _arms(client: object, monkeypatch: pytest.MonkeyPatch) -> tuple[RescoreArms, list[tuple[str, list[int]]]]:
    """Arms whose execution only records the order it was given (no simulation)."""
    arms = RescoreArms(client, ("ours", "antipodal", "antipodal_scored"), seed=0, sampler=AntipodalSampler(seeds=120))
    tried: list[tuple[str, list[int]]] = []

    def fake_execute(scene, robot, start, task, grasps, order):
        tried.append(("scored" if tried else "sampler", list(order)))
        return Outcome(True, "done", "", 90.0, 90.0), order[0]

    monkeypatch.setattr(arms, "_execute", fake_execute)
    return arms, tried


def _task() -> Task:
    return make_task("screw", OrientedBox(np.array([0.55, 0.0, 0.06]), np.eye(3), np.array([0.066, 0.066, 0.12])))


def test_the_scored_arm_executes_in_the_fake_services_order_and_sends_it_the_task(monkeypatch):
    fake = FakeScoreClient()
    arms, tried = _arms(_typed(fake), monkeypatch)
    cloud = PartialCloud(_can_cloud(), (), 0)
    task = _task()
    told = {"load": {"mass": 1.0}, "contact": {"mu": 0.4}}
    result = arms.run(None, None, (0, None), cloud, task, "can-screw-0-00", told)  # type: ignore[arg-type]
    (call,) = fake.calls
    k = len(call["grasps"])
    assert k > 10 and tried[0] == ("sampler", list(range(k)))
    expected = sorted(range(k), key=lambda i: -((i * 37) % k))
    assert tried[1] == ("scored", expected)
    assert result.meta["antipodal"]["scored_order"] == expected
    assert result.meta["antipodal"]["antipodal_scored"] == {
        "executed": expected[0],
        "position": 1,
        "wall_s": pytest.approx(result.meta["antipodal"]["antipodal_scored"]["wall_s"]),
    }
    # the request: the sampler's own grasps and openings, our convention, the task's screw, load and contact
    grasps = AntipodalSampler(seeds=120).sample(cloud.points, np.random.default_rng([0, zlib.crc32(b"can-screw-0-00")]))
    assert call["convention"] == "screwgrasp"
    np.testing.assert_array_equal(call["grasps"], grasps.T_base_tcp)
    np.testing.assert_array_equal(call["widths"], grasps.openings)
    np.testing.assert_array_equal(call["points"], cloud.points)
    (screw,) = call["screws"]  # the task's turn, to be scored along it
    np.testing.assert_allclose(screw["axis"], task.axis)
    np.testing.assert_allclose(screw["point"], task.point)
    assert screw["angle"] == pytest.approx(task.angle) and screw["env_contacts"] == []
    assert call["load"] == told["load"] and call["contact"] == told["contact"] and "screw_axis" not in call
    assert result.outcomes["antipodal"]["success"] and result.meta["antipodal_scored_success"] is True


def test_a_refused_score_fails_the_scored_arm_only(monkeypatch):
    fake = FakeScoreClient(error=GraspServiceError("the cloud is empty", code="too_few_points", status=422))
    arms, tried = _arms(fake, monkeypatch)
    result = arms.run(None, None, (0, None), PartialCloud(_can_cloud(), (), 0), _task(), "t")  # type: ignore[arg-type]
    assert [t for t, _ in tried] == ["sampler"]
    out = result.outcomes["antipodal_scored"]
    assert not out["success"] and out["stage"] == "plan" and out["reason"].startswith("too_few_points")
    assert result.outcomes["antipodal"]["success"]


def test_the_scored_arm_needs_a_client_with_score():
    with pytest.raises(InvalidInputError, match="score"):
        RescoreArms(object(), ("ours", "antipodal_scored"), seed=0)
    assert RescoreArms(object(), ("ours", "antipodal"), seed=0).arms == ("antipodal",)


def test_both_arms_execute_on_a_real_can_each_in_its_own_order(world):
    from sim_harness.camera import CameraConfig
    from sim_harness.capture import capture_object_cloud
    from sim_harness.ground_truth import true_object_box
    from sim_harness.objects import get_object
    from sim_harness.sensor import sensor_model

    scene, robot = world
    robot.reset_home()
    scene.spawn(get_object("soda_can"), (0.55, 0.03), 0.4)
    cloud = capture_object_cloud(
        scene, robot, 3, 0.003, config=CameraConfig(sensor=sensor_model("d415")), teleport=True
    )
    task = make_task("screw", true_object_box(scene))
    sampled = AntipodalSampler().sample(cloud.points, np.random.default_rng([0, zlib.crc32(b"soda-screw")]))
    backwards = {i: float(i) for i in range(len(sampled))}  # the service ranks the sampler's last grasp first
    arms = RescoreArms(FakeScoreClient(backwards), ("ours", "antipodal", "antipodal_scored"), seed=0)
    state, q_home = scene.save_state(), robot.joint_positions()
    result = arms.run(scene, robot, (state, q_home), cloud, task, "soda-screw", None)
    info = result.meta["antipodal"]
    assert info["grasps"] == len(sampled) > 10
    np.testing.assert_allclose(info["T_base_tcp"], sampled.T_base_tcp, atol=5e-7)  # the trial file's grasps
    assert info["scored_order"] == list(range(len(sampled)))[::-1]
    # each arm executed the first grasp of its own order that the arm can follow through the task
    for arm, order in (("antipodal", list(range(len(sampled)))), ("antipodal_scored", info["scored_order"])):
        scene.restore_state(state)
        robot.set_joint_positions(q_home)
        candidates = [(sampled.T_base_tcp[i], sampled.T_base_pregrasp[i]) for i in order]
        chosen = first_feasible(robot, candidates, task, twins=False)
        assert chosen is not None and info[arm]["executed"] == order[chosen.index], arm
        assert info[arm]["position"] == chosen.index + 1
    assert info["antipodal"]["executed"] != info["antipodal_scored"]["executed"]
    assert result.outcomes["antipodal"]["success"], result.outcomes["antipodal"]


def test_objects_chosen_by_kind_are_those_kinds_of_the_tasks_size():
    kinds = ("cylinder", "urdf")
    for task in ("pivot", "pour", "screw", "pour_heavy", "screw_resist", "pivot_wall"):
        pool = [o for o in study_objects() if eligible(o, task, kinds)]
        assert pool and all(o.kind in kinds and sized_for(o, task) for o in pool), task
    pivots = [o.name for o in study_objects() if eligible(o, "pivot", kinds)]
    assert "chips_can" in pivots and "domino" in pivots and "large_marker" in pivots
    assert "domino" not in [o.name for o in study_objects() if eligible(o, "pivot_wall", kinds)]  # 12.7 mm
    # without kinds, today's rule: boxes only pivot
    assert {o.kind for o in study_objects() if eligible(o, "pivot")} == {"box"}


def test_arms_and_object_kinds_are_checked_and_todays_baselines_stay_the_default():
    assert baseline_arms(None, loaded=False) == ("centre",)
    assert baseline_arms(None, loaded=True) == ("centre", "top_down")
    assert baseline_arms(("ours", "top_down", "antipodal"), loaded=False) == ("top_down",)
    with pytest.raises(InvalidInputError, match="gpd"):
        StudyConfig(arms=("ours", "gpd"))
    with pytest.raises(InvalidInputError, match="ours"):
        StudyConfig(arms=("antipodal",))
    with pytest.raises(InvalidInputError, match="sphere"):
        StudyConfig(object_kinds=("sphere",))


def test_the_summary_counts_the_arms_per_task():
    ok, failed = {"success": True, "stage": "done"}, {"success": False, "stage": "task"}
    records = [
        TrialRecord("a", "soda_can", "pivot", 100, 1.0, ok, ok, 1, arms={"antipodal": failed, "antipodal_scored": ok}),
        TrialRecord("b", "jam_jar", "pivot", 100, 1.0, ok, ok, 1, arms={"antipodal": ok, "antipodal_scored": ok}),
    ]
    summary = summarise(records, 1.0, "tiny")
    row = summary.by_task["pivot"]
    assert row["antipodal_success"] == 1 and row["antipodal_scored_success"] == 2 and row["antipodal_rate"] == 0.5
    assert "| pivot | 2/2 | 1/2 | 2/2 |" in to_markdown(summary)


def test_sim_run_takes_arms_and_object_kinds(monkeypatch):
    seen: list[StudyConfig] = []

    def fake_run_study(config, out, **kwargs):
        seen.append(config)
        raise InvalidInputError("stop here", field="test")

    monkeypatch.setattr("screwgrasp.study_runner.run_study", fake_run_study)
    args = ["sim", "run", "--tasks", "pivot", "--arms", "ours,antipodal,antipodal_scored"]
    result = CliRunner().invoke(app, [*args, "--objects-kind", "cylinder,urdf", "--json"])
    assert result.exit_code == 2 and seen[0].arms == ("ours", "antipodal", "antipodal_scored")
    assert seen[0].object_kinds == ("cylinder", "urdf")
    bad = CliRunner().invoke(app, ["sim", "run", "--arms", "ours,gpd", "--json"])
    assert bad.exit_code == 2 and "gpd" in bad.stdout
    CliRunner().invoke(app, ["sim", "run", "--tasks", "pivot", "--json"])
    assert seen[-1].arms is None and seen[-1].object_kinds is None
