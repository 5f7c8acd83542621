"""screwgrasp score on a real cloud: the HTTP body with --json, the same answer as the service, clear errors."""

import json

import numpy as np
from typer.testing import CliRunner

from screwgrasp.cli import app
from screwmetric.geometry import load_cloud
from screwmetric.geometry.pivot import pivot_task
from service.planner.grasp_conventions import convention_from_tcp
from service.planner.gripper_catalogue import GRIPPERS
from service.score_schemas import ScoreResponse

runner = CliRunner()


def _grasps_about(centre, top):
    """Top-down grasps across the box's narrow side through its centre line, a few centimetres apart."""
    out = []
    for dx in (-0.04, 0.0, 0.04):
        T = np.eye(4)
        T[:3, :3] = np.array([[-1.0, 0, 0], [0, 1, 0], [0, 0, -1]])
        T[:3, 3] = [centre[0] + dx, centre[1], top - 0.02]
        out.append(T)
    return np.stack(out)


def test_score_json_is_the_response_body_in_any_convention(real_clouds_dir, tmp_path, client):
    path = real_clouds_dir / "cheezit_cracker_box.ply"
    points = load_cloud(path).points
    task = pivot_task(points)
    centre = points.mean(axis=0)
    grasps = _grasps_about(centre, float(points[:, 2].max()))
    theirs = convention_from_tcp(grasps, "contact_graspnet", GRIPPERS["franka_panda_hand"])
    np.save(tmp_path / "grasps.npy", theirs)
    args = ["--screw-axis", *map(str, task.screw.l), "--screw-point", *map(str, task.edge_mid)]
    for env in task.env:
        args += ["--env-contact", " ".join(map(str, [*env.point, *env.normal]))]
    result = runner.invoke(
        app,
        [
            "score",
            str(path),
            "--grasps",
            str(tmp_path / "grasps.npy"),
            "--convention",
            "contact_graspnet",
            *args,
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    body = ScoreResponse.model_validate(json.loads(result.stdout))
    assert body.convention == "contact_graspnet" and len(body.candidates) == 3
    np.testing.assert_allclose(np.asarray(body.candidates[0].pose.matrix), grasps[body.candidates[0].index], atol=1e-6)
    # the service answers the same ranking for the same request
    served = client.post(
        "/v1/score",
        json={
            "points": points.tolist(),
            "screw": {"axis": task.screw.l.tolist(), "point": task.edge_mid.tolist()},
            "env_contacts": [{"point": list(e.point), "normal": list(e.normal)} for e in task.env],
            "convention": "contact_graspnet",
            "grasps": [{"matrix": g.tolist()} for g in theirs],
        },
    ).json()
    assert [c["index"] for c in served["candidates"]] == [c.index for c in body.candidates]
    table = runner.invoke(app, ["score", str(path), "--grasps", str(tmp_path / "grasps.npy"), *args])
    assert table.exit_code == 0 and "rank" in table.stdout


def test_a_bad_grasps_file_names_the_field(real_clouds_dir, tmp_path):
    (tmp_path / "bad.json").write_text('{"grasps": 3}')
    path = real_clouds_dir / "cheezit_cracker_box.ply"
    result = runner.invoke(
        app,
        [
            "score",
            str(path),
            "--grasps",
            str(tmp_path / "bad.json"),
            "--screw-axis",
            "1",
            "0",
            "0",
            "--screw-point",
            "0",
            "0",
            "0",
            "--json",
        ],
    )
    assert result.exit_code == 2
    assert json.loads(result.stdout)["error"]["field"] == "grasps"
