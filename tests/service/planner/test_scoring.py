"""The shared infeasible fill and min-max normalisation (service.planner.scoring)."""

import numpy as np
import pytest

from screwmetric.geometry.screw import screw_from_axis_point
from screwmetric.socp import make_instance, solve_reference
from screwmetric.socp.normalise import fill_infeasible, min_max
from service.planner.scoring import SocpScorer


def test_fill_infeasible_takes_the_worst_feasible_eta():
    eta = np.array([0.3, np.nan, -0.1, 0.7, np.nan])
    feasible = np.array([True, False, True, True, False])
    np.testing.assert_array_equal(fill_infeasible(eta, feasible), [0.3, -0.1, -0.1, 0.7, -0.1])
    assert np.isnan(eta[1])  # the input is left as it was
    np.testing.assert_array_equal(fill_infeasible(eta[[1, 4]], feasible[[1, 4]]), [0.0, 0.0])


def test_min_max_hand_worked():
    np.testing.assert_allclose(min_max(np.array([2.0, 4.0, 3.0, 2.5])), [0.0, 1.0, 0.5, 0.25])
    np.testing.assert_array_equal(min_max(np.array([0.5, 0.5 + 1e-13])), [1.0, 1.0])
    # A tie tolerance turns a range within it into all ones, and only such a range.
    np.testing.assert_array_equal(min_max(np.array([1.0, 1.0 + 1e-8]), tie=1.5e-8), [1.0, 1.0])
    np.testing.assert_allclose(min_max(np.array([1.0, 1.0 + 2e-8]), tie=1.5e-8), [0.0, 1.0])


def test_socp_scorer_matches_the_cvxpy_reference_and_fills_infeasible_pairs():
    # Contacts across a 6 cm box at the centre of mass and 1, 6 and 8 cm off it along x, l = x
    # (perpendicular to the grasp axis y). At the centre eta = 0.03 (18 - 4.905) = 0.39285 N m by
    # hand (docs/socp.md); the fingers' torsion caps the offset at about 3.5 cm, so the 6 and 8 cm
    # pairs are infeasible and take the worst feasible eta, the 1 cm pair's (the cvxpy reference).
    offsets = [0.0, 0.01, 0.06, 0.08]
    contacts = np.array([[[x, -0.03, 0.0], [x, 0.03, 0.0]] for x in offsets])
    normals = np.broadcast_to(np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]), contacts.shape)
    screw = screw_from_axis_point([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    empty = np.zeros((0, 3))
    scores = SocpScorer()(contacts, normals, screw, empty, empty)
    refs = [
        solve_reference(make_instance(c[0], n[0], c[1], n[1], screw.l)) for c, n in zip(contacts, normals, strict=True)
    ]
    assert [r.status.is_feasible for r in refs] == [True, True, False, False]
    assert refs[0].eta == pytest.approx(0.39285, abs=1e-6)
    assert refs[1].eta < refs[0].eta
    np.testing.assert_allclose(scores, [refs[0].eta, refs[1].eta, refs[1].eta, refs[1].eta], atol=1e-6)
