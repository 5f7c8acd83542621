"""The harness as a client of the real service over loopback: a known pivot, a small study, the CLI.

Every test captures with the ``d415`` sensor, the default (DESIGN.md section 11: the service copes
with what the camera gives); the known pivot also runs with the ``ideal`` one.
"""

import json
from types import SimpleNamespace

import numpy as np
import pytest
from screwgrasp_client import GraspClient
from typer.testing import CliRunner

from screwgrasp.cli import app
from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox
from service.worker.trial import list_trials, read_trial
from sim_harness.camera import CameraConfig
from sim_harness.capture import capture_object_cloud
from sim_harness.execute import GRASP_FORCE, execute_task, first_feasible
from sim_harness.ground_truth import true_object_box
from sim_harness.objects import get_object
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene
from sim_harness.sensor import sensor_model
from sim_harness.study import Study, StudyConfig, eligible, study_objects
from sim_harness.tasks import make_task


@pytest.mark.parametrize("sensor", ["ideal", "d415"])
def test_a_known_box_pivot_succeeds_end_to_end(base_url, sensor):
    with Scene() as scene, GraspClient(base_url) as client:
        robot = PandaRobot(scene)
        robot.reset_home()
        scene.spawn(get_object("cracker_box"), (0.55, 0.0), 0.3)
        config = CameraConfig(sensor=sensor_model(sensor))
        cloud = capture_object_cloud(scene, robot, n_views=3, voxel=0.003, config=config, teleport=True)
        task = make_task("pivot", true_object_box(scene))
        plan = client.plan(cloud.points, screw_axis=task.axis, screw_point=task.point, env_contacts=task.env_contacts)
        chosen = first_feasible(robot, [(p.matrix, p.pregrasp_matrix) for p in plan.poses], task)
        assert chosen is not None
        pose = plan.poses[chosen.index]
        outcome = execute_task(scene, robot, chosen.grasp, chosen.pregrasp, pose.width, task, chosen.hover_q)
    assert outcome.success, outcome
    assert outcome.turned_deg >= 0.8 * 30 and not outcome.dropped and outcome.slip_mm < 20


def test_a_small_study_writes_valid_trials(base_url, tmp_path):
    from sim_harness.recording import StudyRecording

    config = StudyConfig(objects=1, screws=2, tasks=("random", "pour"), task_trials=1, seed=3, sensor="d415")
    recording = StudyRecording(tmp_path / "study.rrd")
    with GraspClient(base_url) as client:
        summary = Study(client, tmp_path / "out", config, recording=recording).run()
    recording.close()
    assert summary.trials == 3 and summary.executed == 1
    assert summary.by_task["random"]["trials"] == 2 and summary.by_task["pour"]["executed"] == 1
    files = list_trials(tmp_path / "out" / "trials")
    assert len(files) == 3
    trials = [read_trial(f) for f in files]  # the service reads what the harness wrote
    executed = next(t for t in trials if t.task == "pour")
    assert isinstance(executed.meta["success"], bool) and "baseline_success" in executed.meta
    assert {t.meta["sensor"] for t in trials} == {"d415"} and summary.sensor == "d415"
    assert executed.response is not None and executed.response["poses"]
    assert executed.plan.env_contacts == []
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["trials"] == 3
    assert (tmp_path / "study.rrd").stat().st_size > 10_000


def test_sim_run_cli_against_a_server(base_url, tmp_path):
    out = tmp_path / "cli"
    result = CliRunner().invoke(
        app,
        [
            *("sim", "run", "--server", base_url, "--objects", "1", "--screws", "2", "--tasks", "random"),
            *("--task-trials", "0", "--views", "2", "--sensor", "d415", "--out", str(out), "--json"),
        ],
    )
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["summary"]["trials"] == 2 and body["fge"]["evaluated"] == 2
    assert body["summary"]["sensor"] == "d415"
    assert body["report"]["overall"]["scored"] == 2
    assert (out / "fge" / "fge_histogram.png").exists()


@pytest.mark.parametrize("task", ["pivot", "pour", "screw"])
def test_every_task_has_enough_objects(task):
    assert sum(eligible(o, task) for o in study_objects()) >= 10
    assert len(study_objects(40)) == 40 and len({o.kind for o in study_objects(6)}) == 3


def test_the_study_plans_over_grpc_too(server, tmp_path):
    from screwgrasp_client.grpc import GrpcGraspClient

    config = StudyConfig(objects=1, screws=1, tasks=("random",), task_trials=0, views=1, seed=5, sensor="d415")
    with GrpcGraspClient(server.grpc) as client:
        summary = Study(client, tmp_path, config).run()
    assert summary.trials == 1 and summary.by_task["random"]["plan_errors"] == 0
    trial = read_trial(list_trials(tmp_path / "trials")[0])
    assert trial.response is not None and trial.response["poses"]


def test_a_d415_study_records_its_sensor_whatever_the_plans(base_url, tmp_path):
    config = StudyConfig(objects=1, screws=1, tasks=("random",), task_trials=0, views=1, seed=2)
    assert config.sensor == "d415"
    with GraspClient(base_url) as client:
        summary = Study(client, tmp_path, config).run()
    assert summary.sensor == "d415" and "sensor d415" in (tmp_path / "summary.md").read_text()
    trial = read_trial(list_trials(tmp_path / "trials")[0])
    assert trial.meta["sensor"] == "d415"  # also when the service refused the cloud


def test_an_unknown_sensor_is_refused(tmp_path):
    with pytest.raises(InvalidInputError):
        Study(None, tmp_path, StudyConfig(sensor="kinect"))  # type: ignore[arg-type]
    result = CliRunner().invoke(app, ["sim", "run", "--sensor", "kinect", "--out", str(tmp_path), "--json"])
    assert result.exit_code == 2 and json.loads(result.stdout)["error"]["field"] == "sensor"


def test_an_unknown_task_is_refused_not_skipped(tmp_path):
    with pytest.raises(InvalidInputError, match=r"'pivit'.*pour_heavy"):
        StudyConfig(tasks=("random", "pivit"))
    result = CliRunner().invoke(app, ["sim", "run", "--tasks", "pour,heavy_pour", "--out", str(tmp_path), "--json"])
    assert result.exit_code == 2 and json.loads(result.stdout)["error"]["field"] == "tasks"


class _Recorder:
    """A client that records each plan's keyword options and passes the call on."""

    def __init__(self, client):
        self.client, self.calls = client, []

    def plan(self, points, **options):
        self.calls.append(options)
        return self.client.plan(points, **options)


@pytest.mark.parametrize("task", ["pour_heavy", "screw_resist", "pivot_wall"])
def test_every_loaded_task_has_enough_objects(task):
    assert sum(eligible(o, task) for o in study_objects()) >= 10


def test_a_loaded_task_tells_our_plan_its_load_and_runs_both_baselines(base_url, tmp_path):
    from sim_harness.loaded_tasks import POUR_MASS

    config = StudyConfig(objects=0, screws=0, tasks=("pour_heavy",), task_trials=1, views=2, seed=4)
    with GraspClient(base_url) as client:
        recorder = _Recorder(client)
        summary = Study(recorder, tmp_path, config).run()
    ours, *rest = recorder.calls
    # Our plan carries the whole object's mass (body and contents) and its shifted centre of mass.
    assert ours["load"]["mass"] == pytest.approx(POUR_MASS)
    assert "force" not in ours["load"]
    # ... and the hand as the simulation has it: the object's friction (the pads' and the table's are
    # 1.0), the force the hand closes with.
    assert ours["contact"]["f_max"] == GRASP_FORCE and ours["contact"]["mu"] == ours["contact"]["mu_env"]
    # The widened plan (if any) is ours too; the last two plans are the baselines', told nothing.
    assert [("load" in c or "contact" in c) for c in rest[-2:]] == [False, False]
    assert all(c["threshold"] == 1e-3 for c in rest[-2:])
    trial = read_trial(list_trials(tmp_path / "trials")[0])
    assert trial.task == "pour_heavy" and trial.meta["load"] == ours["load"]
    assert trial.meta["contact"] == ours["contact"]
    assert {"baseline_outcome", "top_down_outcome"} <= set(trial.meta)
    row = summary.by_task["pour_heavy"]
    assert row["executed"] == 1 and "top_down_success" in row
    assert "baseline (top-down)" in (tmp_path / "summary.md").read_text()


def test_our_arm_tries_every_cell_before_it_gives_up(base_url, tmp_path, monkeypatch):
    # Fault injected: the arm can carry no pose at all. Ours then plans the region, the region widened
    # to WIDE_THRESHOLD and the widest plan, in that order, as many candidates as the baselines get;
    # the baselines plan the widest once each; and the trial records our failure as a plan failure.
    from sim_harness.execute import WIDE_THRESHOLD, WIDEST_PLAN
    from sim_harness.study import _feasible_outcome

    monkeypatch.setattr(Study, "_execute", lambda self, scene, robot, task, plan, order: (
        _feasible_outcome(f"none of the {len(order)} poses is reachable through the task", task), None
    ))  # fmt: skip
    config = StudyConfig(objects=0, screws=0, tasks=("pivot",), task_trials=1, views=2, seed=4)
    with GraspClient(base_url) as client:
        recorder = _Recorder(client)
        Study(recorder, tmp_path, config).run()
    thresholds = [c.get("threshold") for c in recorder.calls]
    assert thresholds == [None, WIDE_THRESHOLD, WIDEST_PLAN["threshold"], WIDEST_PLAN["threshold"]]
    assert recorder.calls[2]["max_poses"] == recorder.calls[3]["max_poses"] == WIDEST_PLAN["max_poses"]
    meta = read_trial(list_trials(tmp_path / "trials")[0]).meta
    assert meta["success"] is False and meta["outcome"]["stage"] == "plan" and meta["region_widened"]


def test_a_trial_whose_object_cannot_be_captured_fails_alone(tmp_path, monkeypatch):
    # A fault injected where the capture happens: each trial records the error, and the study goes on.
    from sim_harness.errors import EmptyCloudError

    def lost(self, scene, robot, spec, name):
        raise EmptyCloudError("no view saw the object")

    monkeypatch.setattr(Study, "_place_task", lost)
    config = StudyConfig(objects=0, screws=0, tasks=("pivot", "pour_heavy"), task_trials=2, views=1)
    summary = Study(_Recorder(None), tmp_path, config).run()
    assert summary.trials == 4 and summary.executed == 0
    assert [r.error for r in summary.records] == ["empty_cloud: no view saw the object"] * 4
    assert summary.by_task["pour_heavy"]["plan_errors"] == 2


class _PlanRequests:
    """A plan client that records the request's keywords (the plan itself is not needed here)."""

    def __init__(self) -> None:
        self.sent: list[dict] = []

    def plan(self, points, **kwargs):
        self.sent.append(kwargs)
        return None


@pytest.mark.parametrize("segments", [0, 1, 3])
def test_our_plan_sends_the_turn_as_equal_screws_and_the_baselines_the_one(tmp_path, segments):
    # oracle: the segments' angles add up to the task's and each is the same line (a turn about its
    # own axis leaves it); a pivot's edge stays where it is through its own turn
    client = _PlanRequests()
    study = Study(client, tmp_path, StudyConfig(turn_segments=segments))  # type: ignore[arg-type]
    box = OrientedBox(np.array([0.5, 0.1, 0.105]), np.eye(3), np.array([0.16, 0.06, 0.21]))
    task = make_task("pivot", box)
    study._plan(SimpleNamespace(points=np.zeros((3, 3))), task, turn=True)  # type: ignore[arg-type]
    study._plan(SimpleNamespace(points=np.zeros((3, 3))), task)  # type: ignore[arg-type]
    ours, baseline = client.sent
    assert "screws" not in baseline and np.allclose(baseline["screw_axis"], task.axis)
    if segments == 0:  # the bare screw, as the baselines send it
        assert ours.keys() == baseline.keys()
        return
    assert "screw_axis" not in ours and "env_contacts" not in ours
    assert len(ours["screws"]) == segments
    assert sum(s["angle"] for s in ours["screws"]) == pytest.approx(task.angle)
    for screw in ours["screws"]:
        np.testing.assert_allclose(screw["axis"], task.axis, atol=1e-12)
        np.testing.assert_allclose(screw["point"], task.point, atol=1e-12)
        np.testing.assert_allclose([p for p, _ in screw["env_contacts"]], task.env_points, atol=1e-9)


def test_a_trials_scene_and_capture_do_not_depend_on_what_ran_before_it(tmp_path):
    """Each trial draws from its own streams (sim_harness.streams): the same trial, the same cloud.

    Between two captures of one trial id, another trial is placed and captured and the IK is sent
    through its random restarts (an unreachable pose): the draws of one shared generator would move
    the second capture's placement, noise and camera. The oracle is the first capture itself.
    """
    study = Study(client=None, out=tmp_path, config=StudyConfig(views=2, seed=9))  # type: ignore[arg-type]
    spec, other = get_object("cracker_box"), get_object("soda_can")
    with Scene() as scene:
        robot = PandaRobot(scene)
        study.begin_trial(robot, "cracker_box-pivot-9-00")
        first, _ = study._place(scene, robot, spec)
        study.begin_trial(robot, "soda_can-pour-9-00")
        study._place(scene, robot, other)
        unreachable = np.eye(4)
        unreachable[:3, 3] = (2.0, 0.0, 0.5)
        assert not robot.ik_solution(unreachable).success
        study.begin_trial(robot, "cracker_box-pivot-9-00")
        again, _ = study._place(scene, robot, spec)
        study.begin_trial(robot, "cracker_box-pivot-9-01")
        next_one, _ = study._place(scene, robot, spec)
    np.testing.assert_array_equal(again.points, first.points)
    assert next_one.points.shape != first.points.shape or not np.array_equal(next_one.points, first.points)
