"""The fast path's own machinery: data layout, batching, solver reuse, threads, bad input."""

import threading

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError, InvalidMetricParamsError
from screwmetric.socp import MetricParams, make_environment, solve_batch, solve_fast, tangent_basis
from screwmetric.socp.layout import conic_layout
from screwmetric.socp.sampling import random_instances


def batch_arrays(samples):
    contacts = np.stack([s.instance.contacts for s in samples])
    normals = np.stack([s.instance.normals for s in samples])
    directions = np.stack([s.instance.direction for s in samples])
    return contacts, normals, directions


def test_single_and_vectorised_values_agree(rng):
    env = make_environment([[0.05, -0.03, -0.1], [0.05, 0.03, -0.1]], [[0, 0, 1], [0, 0.6, 0.8]])
    layout = conic_layout(2)
    normals = rng.normal(size=(5, 2, 3))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    contacts = rng.uniform(-0.1, 0.1, (5, 2, 3))
    directions = rng.normal(size=(5, 3))
    mu = rng.uniform(0.2, 0.5, 5)
    vec = layout.values(contacts, normals, tangent_basis(normals), directions, env, mu, 0.4, 0.01)
    for i in range(5):
        single = layout.values_single(contacts[i], normals[i], directions[i], env, mu[i], 0.4, 0.01)
        np.testing.assert_array_equal(single, vec[i])
    assert vec.shape == (5, layout.nnz)


def test_batch_equals_one_at_a_time_and_reused_solver_equals_fresh():
    samples = [s for s in random_instances(60, seed=5) if s.family != "pivot"]
    contacts, normals, directions = batch_arrays(samples)
    batch = solve_batch(contacts, normals, directions)
    for i, s in enumerate(samples):
        single = solve_fast(s.instance)
        assert batch.status[i] == single.status
        if single.eta is not None:
            assert batch.eta[i] == pytest.approx(single.eta, abs=1e-9)
            np.testing.assert_allclose(batch.finger_forces[i], single.forces.finger_forces, atol=1e-6)
        else:
            assert np.isnan(batch.eta[i])
    # Solving in reverse order (different solver history) gives the same answers.
    rev = solve_batch(contacts[::-1], normals[::-1], directions[::-1])
    np.testing.assert_allclose(rev.eta[::-1], batch.eta, atol=1e-9, equal_nan=True)


def test_mu_override_matches_params():
    s = random_instances(3, seed=1)[1].instance
    contacts, normals = s.contacts[None].repeat(3, 0), s.normals[None].repeat(3, 0)
    mus = np.array([0.2, 0.3, 0.5])
    batch = solve_batch(contacts, normals, s.direction, mu=mus)
    for i, mu in enumerate(mus):
        expected = solve_fast(s, MetricParams(mu=float(mu)))
        if expected.eta is None:
            assert not batch.status[i].is_feasible
        else:
            assert batch.eta[i] == pytest.approx(expected.eta, abs=1e-9)
    feasible = batch.feasible
    assert np.all(np.diff(batch.eta[feasible]) > 0)  # more friction, more moment


def test_threads_get_their_own_solvers():
    samples = [s for s in random_instances(40, seed=9) if s.family != "pivot"]
    contacts, normals, directions = batch_arrays(samples)
    expected = solve_batch(contacts, normals, directions).eta
    results: dict[int, np.ndarray] = {}

    def work(k):
        order = np.random.default_rng(k).permutation(len(samples))
        out = solve_batch(contacts[order], normals[order], directions[order]).eta
        back = np.empty_like(out)
        back[order] = out
        results[k] = back

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        np.testing.assert_allclose(results[k], expected, atol=1e-9, equal_nan=True)


def test_empty_batch_and_bad_shapes():
    empty = solve_batch(np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), [0, 0, 1])
    assert len(empty) == 0
    with pytest.raises(InvalidInputError):
        solve_batch(np.zeros((2, 3)), np.zeros((2, 3)), [0, 0, 1])
    with pytest.raises(InvalidInputError):
        solve_batch(np.zeros((1, 2, 3)), np.zeros((2, 2, 3)), [0, 0, 1])
    with pytest.raises(InvalidInputError):
        solve_batch(np.zeros((1, 2, 3)), np.zeros((1, 2, 3)), [0, 0, 1], [[0, 0, 0]], None)
    with pytest.raises(InvalidInputError):
        solve_batch(np.zeros((1, 2, 3)), np.zeros((1, 2, 3)), [0, 0, 1], mu=[-1.0])


@pytest.mark.parametrize(
    "changes",
    [{"mu": 0.0}, {"mu_env": -1.0}, {"e_r": 0.0}, {"f_max": float("inf")}, {"mass": -0.1}, {"gravity": (0, 0)}],
)
def test_bad_params_raise(changes):
    with pytest.raises(InvalidMetricParamsError) as info:
        MetricParams(**changes)
    assert info.value.field == next(iter(changes))


@pytest.mark.parametrize(
    "args",
    [
        ([0, 0, 0, 0], [0, 1, 0], [0, 0, 0], [0, -1, 0], [1, 0, 0]),  # a 4-vector contact
        ([0, 0, 0], [0, 2, 0], [0, 0, 0], [0, -1, 0], [1, 0, 0]),  # non-unit normal
        ([0, 0, np.inf], [0, 1, 0], [0, 0, 0], [0, -1, 0], [1, 0, 0]),  # not finite
    ],
)
def test_make_instance_refuses_bad_vectors(args):
    from screwmetric.socp import make_instance

    with pytest.raises(InvalidInputError):
        make_instance(*args)
    with pytest.raises(InvalidInputError):
        make_instance([0, 0, 0], [0, 1, 0], [0, 0, 0], [0, -1, 0], [1, 0, 0], [[0, 0, 0]], [[0, 0, 1], [0, 0, 1]])
