"""Single-trial FGE (DESIGN.md section 6)."""

import pytest

from screwgrasp.benchmarks.scenes import pivot_task
from screwmetric.errors import InvalidInputError
from screwmetric.geometry import load_cloud
from service.planner.fge import fge_trial
from service.planner.scoring import SocpScorer
from service.planner.types import PlanOptions


def test_network_reaches_the_optimum_on_a_pivot(scene, scorer):
    result = fge_trial(scene.points, scene.screw, PlanOptions(env_contacts=scene.env), k=10, m=100, network=scorer)
    assert result.fge >= 0.95 and result.fge_at_1 >= 0.9
    assert result.fge > result.baselines["random"].fge
    assert result.fge_at_1 > result.baselines["random"].fge_at_1
    assert result.eta_best_network <= result.eta_best_socp + 1e-9
    assert 0.0 <= result.baselines["centre"].fge <= 1.0
    assert result.occupied_cells > 100 and result.infeasible_cells == 0


def test_the_socp_as_its_own_scorer_scores_one(scene):
    result = fge_trial(scene.points, scene.screw, PlanOptions(env_contacts=scene.env), k=5, m=50, network=SocpScorer())
    assert result.fge == pytest.approx(1.0, abs=1e-6)
    assert result.fge_at_1 >= 0.97  # cell ranks average 4 corners; the pair is the cell centre


def test_random_baseline_is_seeded(scene, scorer):
    opts = PlanOptions(env_contacts=scene.env)
    a = fge_trial(scene.points, scene.screw, opts, k=5, m=50, network=scorer, seed=1, random_draws=200)
    b = fge_trial(scene.points, scene.screw, opts, k=5, m=50, network=scorer, seed=1, random_draws=200)
    assert a.baselines["random"] == b.baselines["random"]
    # More cells from the network can only help.
    wide = fge_trial(scene.points, scene.screw, opts, k=20, m=50, network=scorer)
    assert wide.fge >= a.fge - 1e-12


def test_bad_k_and_m(scene, scorer):
    with pytest.raises(InvalidInputError):
        fge_trial(scene.points, scene.screw, k=10, m=10, network=scorer)


def test_all_infeasible_trial_has_no_fge(scene, scorer):
    # 5 kg in the default 30 N / mu 0.3 fingers cannot be held, with or without the table.
    from screwmetric.socp.problem import MetricParams

    opts = PlanOptions(params=MetricParams(mass=5.0))
    result = fge_trial(scene.points, scene.screw, opts, k=5, m=50, network=scorer)
    assert result.fge is None and result.fge_at_1 is None
    assert result.infeasible_cells == result.occupied_cells


@pytest.mark.parametrize("name", ["cheezit_cracker_box", "domino_sugar_box"])
def test_real_clouds_pivot_fge(real_clouds_dir, scorer, name):
    points = load_cloud(real_clouds_dir / f"{name}.ply").points
    task = pivot_task(points)
    result = fge_trial(points, task.screw, PlanOptions(env_contacts=task.env), k=5, m=50, network=scorer)
    assert result.fge >= 0.95 and result.fge_at_1 >= 0.9
    assert result.fge > result.baselines["random"].fge
