"""Chunks are pure functions of (family, seed, index), with labels as docs/data.md defines them."""

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from models.data.chunks import ChunkSpec, cuboid_screws, family_spec, generate_chunk
from models.data.screws import pivot_screw, sample_screw
from models.features import FEATURE_NAMES
from screwmetric.errors import InvalidInputError
from screwmetric.socp import make_instance, solve_fast

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "datagen"


@pytest.mark.parametrize(("family", "draws"), [("v1", 3), ("v2", 2)])
def test_chunk_reproduces_the_committed_sample(family, draws):
    committed = pq.read_table(SAMPLE / family / "chunk-00001.parquet").to_pydict()
    fresh = generate_chunk(ChunkSpec(family, 1, 7, draws))["columns"]
    assert set(committed) == set(fresh)
    for name, values in committed.items():
        if isinstance(values[0], str):
            assert list(fresh[name]) == values
        elif name in ("eta_mean", "label"):
            # SOCP values: equal to the solver's tolerance (1e-8 relative), not bit for bit.
            np.testing.assert_allclose(fresh[name], values, atol=1e-6, err_msg=name)
        else:
            np.testing.assert_array_equal(fresh[name], values, err_msg=name)


def test_labels_are_normalised_per_group():
    columns = generate_chunk(ChunkSpec("v2", 0, 3, 2))["columns"]
    for gid in np.unique(columns["group"]):
        mask = columns["group"] == gid
        labels = columns["label"][mask]
        assert labels.min() == pytest.approx(0.0) and labels.max() == pytest.approx(1.0)
        order = np.argsort(columns["eta_mean"][mask])
        assert np.all(np.diff(labels[order]) >= -1e-12)  # the label is monotone in eta


def test_v1_is_the_paper_pivot_family():
    fam = family_spec("v1")
    assert fam.draws == 50 and fam.cuboids == 144
    for index in range(5):
        extents, screws, _ = cuboid_screws(ChunkSpec("v1", index, 0, 50))
        assert np.all(extents >= fam.extents_low) and np.all(extents <= fam.extents_high)
        assert extents[1] < 0.08  # fits the gripper
        (task,) = screws
        assert task.family == "pivot"
        assert abs(abs(task.screw.l[1]) - 1.0) < 1e-12  # along the edge, perpendicular to the contact faces
        np.testing.assert_allclose(task.env_points[:, 2], -extents[2] / 2)  # bottom edge ends
        mid = task.env_points.mean(axis=0)
        np.testing.assert_allclose(np.cross(mid, task.screw.l), task.screw.m, atol=1e-12)  # p = edge midpoint


def test_v2_draws_every_screw_family():
    families = set()
    for index in range(10):
        _, screws, _ = cuboid_screws(ChunkSpec("v2", index, 0, 10))
        assert len(screws) == 8
        families.update(t.family for t in screws)
    assert families == {"pivot", "horizontal", "pour", "vertical", "long_axis", "random"}


@pytest.mark.parametrize("edge", [0, 1, 2, 3])
def test_pivot_direction_lifts_the_centre_of_mass(edge):
    extents = np.array([0.12, 0.06, 0.2])
    task = pivot_screw(extents, edge)
    mid = task.env_points.mean(axis=0)
    assert np.cross(task.screw.l, -mid)[2] > 0
    # Grasping far from the edge gives a larger eta than near it (same physics as the SOCP tests).
    far = -np.sign(mid[:2]) * 0.5 * extents[:2] * 0.8
    if edge in (0, 1):  # contacts on the +-y faces: move along x
        near_inst = make_instance(
            [mid[0] * 0.8, -0.03, -0.08],
            [0, 1, 0],
            [mid[0] * 0.8, 0.03, -0.08],
            [0, -1, 0],
            task.screw.l,
            task.env_points,
            task.env_normals,
        )
        far_inst = make_instance(
            [far[0], -0.03, 0.08],
            [0, 1, 0],
            [far[0], 0.03, 0.08],
            [0, -1, 0],
            task.screw.l,
            task.env_points,
            task.env_normals,
        )
        assert solve_fast(far_inst).eta > solve_fast(near_inst).eta


def test_unknown_families_raise():
    with pytest.raises(InvalidInputError):
        family_spec("v3")
    with pytest.raises(InvalidInputError):
        sample_screw(np.random.default_rng(0), np.ones(3), "helix")
    with pytest.raises(InvalidInputError):
        pivot_screw(np.ones(3), 4)


def test_feature_columns_hold_contacts_and_plucker_screw():
    columns = generate_chunk(ChunkSpec("v1", 2, 0, 1))["columns"]
    feats = np.stack([columns[n] for n in FEATURE_NAMES], axis=1)
    l, m = feats[:, 6:9], feats[:, 9:12]
    np.testing.assert_allclose(np.linalg.norm(l, axis=1), 1.0)
    np.testing.assert_allclose(np.sum(l * m, axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(feats[:, 1], -columns["dy"] / 2)  # c_1 on the -y face
    np.testing.assert_allclose(feats[:, 4], columns["dy"] / 2)
