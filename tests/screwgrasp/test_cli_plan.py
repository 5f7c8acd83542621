"""screwgrasp plan and fge eval on the real clouds (DESIGN.md sections 6 and 8)."""

import json
import os
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from models.names import DEFAULT_MODEL
from screwgrasp.cli import app
from screwmetric.geometry import load_cloud
from screwmetric.geometry.pivot import pivot_task
from screwmetric.geometry.synthetic import box_scene
from service.schemas import PlanResponse

runner = CliRunner()
MODEL = os.environ.get("SCREWGRASP_TEST_MODEL", DEFAULT_MODEL)


def pivot_args(path):
    task = pivot_task(load_cloud(path).points)
    args = ["--screw-axis", *map(str, task.screw.l), "--screw-point", *map(str, task.edge_mid)]
    for env in task.env:
        args += ["--env-contact", " ".join(map(str, [*env.point, *env.normal]))]
    return [*args, "--model", MODEL]


def test_plan_json_is_the_response_body(real_clouds_dir, tmp_path):
    path = real_clouds_dir / "cheezit_cracker_box.ply"
    rrd = tmp_path / "plan.rrd"
    result = runner.invoke(
        app, ["plan", str(path), *pivot_args(path), "--certify", "--include", "all", "--json", "--rerun", str(rrd)]
    )
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    PlanResponse.model_validate(body)  # exactly the wire schema, no extra fields
    for key in (
        "frame_id",
        "object_frame",
        "bounding_box",
        "contact_faces",
        "grid",
        "region",
        "poses",
        "gripper",
        "timing_ms",
        "model",
        "cloud",
    ):
        assert key in body
    assert body["frame_id"] == "base" and body["model"] == MODEL
    assert set(body["bounding_box"]) >= {"center", "rotation", "extents"}
    assert body["cloud"]["received"] == load_cloud(path).points.shape[0]
    assert (body["cloud"]["cloud_filter"], body["cloud"]["segment"]) == ("robust", "none")
    assert {"ci", "cj", "score", "occupied"} <= set(body["grid"][0])
    assert body["include"] == ["grid", "region_points", "point_scores"]
    cells = sum((f["grid_shape"][0] - 1) * (f["grid_shape"][1] - 1) for f in body["contact_faces"])
    assert len(body["grid"]) == cells  # every cell of every face pair
    region = body["region"]
    assert len(region["indices"]) == len(region["scores"]) == region["count"] > 0
    points = load_cloud(path).points
    np.testing.assert_allclose(region["centroid"], points[region["indices"]].mean(axis=0), atol=1e-6)
    scores = np.asarray(body["point_scores"])
    assert scores.shape == (points.shape[0],)
    np.testing.assert_allclose(scores[region["indices"]], region["scores"])
    assert region["score_min"] == pytest.approx(min(region["scores"])) and region["score_max"] <= 1.0
    removed = body["cloud"]["received"] - body["cloud"]["kept"]
    assert np.count_nonzero(scores == -1.0) == removed  # the points conditioning removed
    pose = body["poses"][0]
    for key in (
        "rank",
        "score",
        "position",
        "quaternion_xyzw",
        "matrix",
        "pregrasp_position",
        "approach",
        "closing",
        "width",
        "contacts",
    ):
        assert key in pose
    assert pose["certificate"]["status"] == "optimal"
    assert np.allclose(np.asarray(pose["matrix"])[:3, 3], pose["position"])
    assert rrd.is_file() and rrd.stat().st_size > 1000


def test_the_default_answer_is_lean(real_clouds_dir):
    """Issue #13: ten poses, the box, frames, the region's summary and the cloud report in at most 8 KB."""
    path = real_clouds_dir / "cheezit_cracker_box.ply"
    result = runner.invoke(app, ["plan", str(path), *pivot_args(path), "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert len(body["poses"]) == 10
    assert body["include"] == [] and body["grid"] == [] and body["point_scores"] == []
    assert body["region"]["indices"] == [] and body["region"]["count"] > 0
    assert len(json.dumps(body, separators=(",", ":")).encode()) <= 8 * 1024


def test_plan_human_table(real_clouds_dir):
    path = real_clouds_dir / "domino_sugar_box.ply"
    result = runner.invoke(app, ["plan", str(path), *pivot_args(path)])
    assert result.exit_code == 0, result.output
    assert "rank" in result.stdout and "timing (ms)" in result.stdout


def test_plan_bad_screw_and_bad_env(real_clouds_dir):
    path = str(real_clouds_dir / "domino_sugar_box.ply")
    bad = runner.invoke(app, ["plan", path, "--screw-axis", "0", "0", "0", "--screw-point", "0", "0", "0", "--json"])
    assert bad.exit_code == 2 and json.loads(bad.stdout)["error"]["code"] == "invalid_screw"
    env = runner.invoke(
        app,
        ["plan", path, "--screw-axis", "0", "0", "1", "--screw-point", "0", "0", "0", "--env-contact", "1 2", "--json"],
    )
    assert env.exit_code == 2 and json.loads(env.stdout)["error"]["field"] == "env_contacts"


@pytest.mark.parametrize("name", ["cheezit_cracker_box", "domino_sugar_box"])
def test_fge_eval_json(real_clouds_dir, name):
    path = real_clouds_dir / f"{name}.ply"
    result = runner.invoke(app, ["fge", "eval", str(path), *pivot_args(path), "--k", "5", "--m", "50", "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert set(body) >= {"fge", "fge_at_1", "k", "m", "eta_best_network", "eta_best_socp", "baselines"}
    assert set(body["baselines"]) == {"random", "centre"}
    assert body["fge"] >= 0.95 and body["fge_at_1"] >= 0.9
    assert body["fge"] > body["baselines"]["random"]["fge"]


def test_bench_plan_json():
    start = time.perf_counter()
    result = runner.invoke(app, ["bench", "plan", "--points", "2000", "--runs", "50", "--model", MODEL, "--json"])
    elapsed_ms = (time.perf_counter() - start) * 1e3
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["points"] == 2000 and body["runs"] == 50
    assert set(body["stages_ms"]) >= {"condition", "box", "score", "region", "poses"}
    # Milliseconds: half the 50 timed plans take at least the median, all within the command's
    # wall time; and each stage is a part of its plan, so no stage's median exceeds the plan's.
    assert 50 / 2 * body["p50_ms"] <= elapsed_ms
    assert max(body["stages_ms"].values()) <= body["p50_ms"]


@pytest.mark.parametrize("command", [["plan"], ["fge"], ["fge", "eval"], ["bench", "plan"]])
def test_help(command):
    assert runner.invoke(app, [*command, "--help"]).exit_code == 0


# --- cloud conditioning flags ----------------------------------------------------------------


class _StopError(Exception):
    """Raised by the stubs below once they have seen the options."""


@pytest.fixture()
def seen_options(monkeypatch):
    """Replace the planner, the FGE and the network loader: record the PlanOptions the CLI built."""
    import service.planner.fge
    import service.planner.pipeline

    seen = []

    def record(points, screw, options, **kwargs):
        seen.append(options)
        raise _StopError

    monkeypatch.setattr(service.planner.pipeline, "plan", record)
    monkeypatch.setattr(service.planner.pipeline, "network_scorer", lambda model: None)
    monkeypatch.setattr(service.planner.fge, "fge_trial", record)
    return seen


CLOUD_FLAGS = ["--cloud-filter", "none", "--segment", "auto", "--object-hint", "0.5", "0.1", "0.05"]


@pytest.mark.parametrize("command", [["plan"], ["fge", "eval"]])
def test_cloud_flags_reach_plan_options(tmp_path, seen_options, command):
    path = tmp_path / "cloud.npy"
    np.save(path, np.random.default_rng(3).uniform(-0.03, 0.03, (200, 3)))
    screw = ["--screw-axis", "0", "1", "0", "--screw-point", "0", "0", "-0.03"]
    result = runner.invoke(app, [*command, str(path), *screw, *CLOUD_FLAGS, "--json"])
    assert isinstance(result.exception, _StopError), result.output
    options = seen_options[0]
    assert (options.cloud_filter, options.segment, options.object_hint) == ("none", "auto", (0.5, 0.1, 0.05))
    runner.invoke(app, [*command, str(path), *screw, "--json"])
    defaults = seen_options[1]
    assert (defaults.cloud_filter, defaults.segment, defaults.object_hint) == ("robust", "none", None)


@pytest.mark.parametrize(
    ("flags", "field"), [(["--cloud-filter", "foo"], "cloud_filter"), (["--segment", "manual"], "segment")]
)
def test_bad_cloud_flag_is_an_error_naming_its_field(tmp_path, flags, field):
    path = tmp_path / "cloud.npy"
    np.save(path, np.random.default_rng(3).uniform(-0.03, 0.03, (200, 3)))
    screw = ["--screw-axis", "0", "1", "0", "--screw-point", "0", "0", "-0.03"]
    result = runner.invoke(app, ["plan", str(path), *screw, *flags, "--json"])
    assert result.exit_code == 2, result.output
    error = json.loads(result.stdout)["error"]
    assert error["code"] == "invalid_input" and error["field"] == field


def test_plan_json_reports_the_cloud(real_clouds_dir):
    path = real_clouds_dir / "domino_sugar_box.ply"
    points = load_cloud(path).points
    result = runner.invoke(app, ["plan", str(path), *pivot_args(path), "--cloud-filter", "none", "--json"])
    assert result.exit_code == 0, result.output
    cloud = PlanResponse.model_validate(json.loads(result.stdout)).cloud
    assert (cloud.cloud_filter, cloud.segment, cloud.estimator) == ("none", "none", "min_max")
    assert cloud.received == cloud.kept == points.shape[0] and cloud.outliers == 0
    assert cloud.noise_m is None and cloud.support_plane is None


def test_plan_a_sequence_from_a_screws_file(real_clouds_dir, tmp_path):
    """``--screws FILE``: the in-process sequence plan's answer, and a refusal naming the field."""
    from screwmetric.geometry.screw import screw_from_axis_point
    from service.planner.pipeline import network_scorer, plan_sequence
    from service.planner.task import ScrewSegment

    path = real_clouds_dir / "cheezit_cracker_box.ply"
    points = load_cloud(path).points
    task = pivot_task(points)
    up = [0.0, 0.0, 1.0]
    centre = points.mean(axis=0).tolist()
    env = [{"point": list(map(float, e.point)), "normal": list(map(float, e.normal))} for e in task.env]
    segments = [
        {"axis": task.screw.l.tolist(), "point": task.edge_mid.tolist(), "angle": 0.3, "env_contacts": env},
        {"axis": up, "point": centre, "angle": 1.2},
    ]
    file = tmp_path / "task.json"
    file.write_text(json.dumps(segments))
    result = runner.invoke(app, ["plan", str(path), "--screws", str(file), "--model", MODEL, "--json"])
    assert result.exit_code == 0, result.output
    body = PlanResponse.model_validate(json.loads(result.stdout))
    expected = plan_sequence(
        points,
        [ScrewSegment(task.screw, 0.3, task.env), ScrewSegment(screw_from_axis_point(up, centre), 1.2)],
        scorer=network_scorer(MODEL),
    ).sequence
    assert body.sequence is not None and expected is not None
    assert body.sequence.regrasps == expected.regrasps and body.sequence.single_grasp == expected.single_grasp
    assert [(g.first, g.last, g.region_cells) for g in body.sequence.grasps] == [
        (g.first, g.last, g.region_cells) for g in expected.grasps
    ]
    human = runner.invoke(app, ["plan", str(path), "--screws", str(file), "--model", MODEL])
    assert human.exit_code == 0 and "sequence: 2 segments" in human.stdout
    both = runner.invoke(
        app, ["plan", str(path), "--screws", str(file), "--screw-axis", "0", "0", "1", "--screw-point", "0", "0", "0"]
    )
    assert both.exit_code == 2
    file.write_text("{}")
    bad = runner.invoke(app, ["plan", str(path), "--screws", str(file), "--json"])
    assert bad.exit_code == 2 and json.loads(bad.stdout)["error"]["field"] == "screws"


def test_plan_takes_a_load_and_a_contact_model_as_json(real_clouds_dir):
    """``--load`` and ``--contact`` reach the plan: exact, the reason naming each; a bad field is refused by name."""
    path = real_clouds_dir / "cheezit_cracker_box.ply"
    flags = ["--load", '{"mass": 0.9}', "--contact", '{"f_max": 45, "mu": 0.45}', "--max-poses", "2", "--json"]
    result = runner.invoke(app, ["plan", str(path), *pivot_args(path), *flags])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["scorer"] == "socp"
    assert all(name in body["scorer_reason"] for name in ("mass", "f_max"))
    bad = runner.invoke(app, ["plan", str(path), *pivot_args(path), "--contact", '{"grip": 45}', "--json"])
    assert bad.exit_code == 2 and json.loads(bad.stdout)["error"]["field"].startswith("contact")


def test_plan_reads_a_bags_pointcloud2_as_the_same_points_in_a_file(real_clouds_dir, tmp_path):
    """A real cloud recorded in an MCAP bag (by rosbags) plans as the float32 points saved as .npy."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from service.ros import pointcloud2, pointcloud2_cdr, typestore

    path = real_clouds_dir / "cheezit_cracker_box.ply"
    points = load_cloud(path).points.astype("<f4")
    bag = tmp_path / "capture"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/camera/depth/points", "sensor_msgs/msg/PointCloud2", typestore=typestore())
        writer.write(conn, 5, pointcloud2_cdr(pointcloud2(points[::-1], "decoy", 5)))  # another message first
        writer.write(conn, 9, pointcloud2_cdr(pointcloud2(points, "camera_color_optical_frame", 9_000_000_001)))
    npy = tmp_path / "cloud.npy"
    np.save(npy, points.astype(np.float64))
    args = pivot_args(path)
    from_bag = runner.invoke(
        app, ["plan", str(bag), "--topic", "/camera/depth/points", "--message", "1", *args, "--format", "ros", "--json"]
    )
    from_file = runner.invoke(app, ["plan", str(npy), *args, "--frame-id", "camera_color_optical_frame", "--json"])
    assert from_bag.exit_code == 0, from_bag.output
    assert from_file.exit_code == 0, from_file.output
    a, b = json.loads(from_bag.stdout), json.loads(from_file.stdout)
    assert a["poses"] and [p["matrix"] for p in a["poses"]] == [p["matrix"] for p in b["poses"]]
    assert a["frame_id"] == b["frame_id"] == "camera_color_optical_frame"
    assert a["ros"]["poses"][0]["header"]["stamp"] == {"sec": 9, "nanosec": 1}
    no_topic = runner.invoke(app, ["plan", str(bag), *args, "--json"])
    assert no_topic.exit_code == 2 and json.loads(no_topic.stdout)["error"]["field"] == "topic"


def test_gripper_commands_list_the_hands_and_import_graspgens_yaml(tmp_path):
    listed = runner.invoke(app, ["gripper", "list", "--json"])
    assert listed.exit_code == 0, listed.output
    assert set(json.loads(listed.stdout)) == {"franka_panda_hand", "robotiq_2f_85", "robotiq_2f_140"}
    yaml_file = tmp_path / "robotiq_2f_85.yaml"
    yaml_file.write_text("approach_direction: [0., 0., 1.]\nwidth: 0.085\ndepth: 0.130324\n")
    imported = runner.invoke(app, ["gripper", "from-graspgen", str(yaml_file), "--base", "robotiq_2f_85"])
    assert imported.exit_code == 0, imported.output
    hand = json.loads(imported.stdout)
    assert (hand["name"], hand["max_opening"], hand["tcp_offset"]) == ("robotiq_2f_85", 0.085, 0.130324)
    assert hand["palm_height"] + hand["finger_depth"] == pytest.approx(0.130324)
    bad = runner.invoke(app, ["gripper", "from-graspgen", str(yaml_file), "--base", "schunk"])
    assert bad.exit_code == 2 and json.loads(bad.stdout)["error"]["field"] == "base"


def test_plan_says_why_it_has_no_pose(tmp_path):
    # A 74 mm box: the Panda's 80 mm opening less its 5 mm clearance each side leaves no pose.
    scene = box_scene(extents=(0.2, 0.074, 0.12), n=3000, seed=2)
    path = tmp_path / "wide.npy"
    np.save(path, scene.points)
    screw = ["--screw-axis", *map(str, scene.screw.l), "--screw-point", *map(str, scene.edge_mid), "--model", MODEL]
    body = json.loads(runner.invoke(app, ["plan", str(path), *screw, "--json"]).stdout)
    checks = body["pose_checks"]
    assert body["poses"] == [] and checks["too_wide"] == checks["candidates"] == 3 * checks["centres"] > 0
    human = runner.invoke(app, ["plan", str(path), *screw])
    assert human.exit_code == 0, human.output
    n = checks["candidates"]
    assert f"poses: 0 of 0 feasible ({n} tried: {n} too wide for the hand)" in human.stdout
