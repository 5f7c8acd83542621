"""Single-trial FGE (DESIGN.md section 6)."""

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry import load_cloud
from screwmetric.geometry.pivot import pivot_task
from service.planner.fge import ETA_DIGITS, fge_scores, fge_trial
from service.planner.scoring import SocpScorer
from service.planner.types import PlanOptions


def test_network_reaches_the_optimum_on_a_pivot(scene, scorer):
    result = fge_trial(scene.points, scene.screw, PlanOptions(env_contacts=scene.env), k=10, m=100, network=scorer)
    assert result.fge >= 0.95 and result.fge_at_1 >= 0.9
    assert result.fge > result.baselines["random"].fge
    assert result.fge_at_1 > result.baselines["random"].fge_at_1
    # A pivot's eta grows with the grasp's distance from the edge (docs/socp.md), so the cell
    # nearest the face centre is not the best one: the network must beat the task-agnostic grasp.
    assert result.fge_at_1 > result.baselines["centre"].fge_at_1 + 0.1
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


# Hand-built trials for fge_scores: five cells, etas in N m, the last one infeasible.
ETA = np.array([0.2, 0.5, 0.3, 0.1, np.nan])
FEASIBLE = np.array([True, True, True, True, False])
SOCP_RANK = np.array([0.2, 0.5, 0.3, 0.1, 0.0])
NETWORK = np.array([0.9, 0.1, 0.5, 0.2, 0.95])  # ranks the infeasible cell first, then cell 0
CENTRE = np.array([0.03, 0.01, 0.02, 0.04, 0.05])  # cell 1 is nearest the centre


def test_hand_worked_fge_with_an_infeasible_cell():
    one = fge_scores(ETA, FEASIBLE, NETWORK, SOCP_RANK, CENTRE, k=1, m=2, random_draws=20000)
    # The infeasible cell takes the worst feasible eta, 0.1; compared with the SOCP's top 2
    # (0.5, 0.3): [0.1, 0.5, 0.3] -> [0, 1, 0.5], so FGE = 0; over all cells 0.1 is the minimum.
    assert one.fge == pytest.approx(0.0, abs=1e-12) and one.fge_at_1 == pytest.approx(0.0, abs=1e-12)
    assert one.eta_best_network is None and one.eta_best_socp == pytest.approx(0.5)
    assert (one.occupied_cells, one.infeasible_cells) == (5, 1)
    # Nearest the centre is cell 1, the optimum.
    assert one.baselines["centre"] == pytest.approx(type(one.baselines["centre"])(1.0, 1.0))
    # Random: FGE@1 is the mean of the normalised etas [0.25, 1, 0.5, 0, 0] = 0.35; FGE with k = 1
    # is 1 only when the drawn cell is cell 1 (any other cell is the minimum of its three): 0.2.
    assert one.baselines["random"].fge_at_1 == pytest.approx(0.35, abs=0.01)
    assert one.baselines["random"].fge == pytest.approx(0.2, abs=0.01)
    two = fge_scores(ETA, FEASIBLE, NETWORK, SOCP_RANK, CENTRE, k=2, m=2)
    # Network's top 2 (0.1 filled, 0.2) with (0.5, 0.3): (0.2 - 0.1) / (0.5 - 0.1) = 0.25.
    assert two.fge == pytest.approx(0.25)


def test_etas_equal_to_within_the_solver_tolerance_are_a_tie():
    # 20 etas within 3e-9 N m of each other, straddling a rounding step of 1e-8: the solver
    # cannot tell them apart, so every cell is the optimum (the network ranks them worst first).
    eta = 0.123456785 + np.linspace(-1.5e-9, 1.5e-9, 20)
    assert np.unique(np.round(eta, ETA_DIGITS)).size == 2  # they do round one step apart
    network = -eta
    result = fge_scores(eta, np.ones(20, bool), network, eta, np.arange(20.0), k=2, m=5, random_draws=50)
    assert result.fge == 1.0 and result.fge_at_1 == 1.0
    assert result.baselines["random"] == type(result.baselines["random"])(1.0, 1.0)
    assert result.baselines["centre"] == type(result.baselines["centre"])(1.0, 1.0)


def test_etas_two_tolerance_steps_apart_are_not_a_tie():
    # Just beyond the tolerance: 0.4, 0.4 + 1e-8, 0.4 + 2e-8 N m normalise to 0, 0.5, 1.
    eta = np.array([0.4, 0.4 + 1e-8, 0.4 + 2e-8])
    network = np.array([0.0, 1.0, 0.5])  # the middle cell first
    result = fge_scores(eta, np.ones(3, bool), network, eta, np.zeros(3), k=1, m=3, random_draws=50)
    assert result.fge == pytest.approx(0.5, abs=1e-6) and result.fge_at_1 == pytest.approx(0.5, abs=1e-6)
