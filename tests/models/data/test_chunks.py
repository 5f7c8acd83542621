"""Chunks are pure functions of (family, seed, index), with labels as docs/data.md defines them."""

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from models.data.chunks import (
    SOLVER_TIE,
    ChunkSpec,
    cuboid_screws,
    family_screw_families,
    family_spec,
    generate_chunk,
    grid_pitch,
)
from models.data.screws import V2_SCREW_FAMILIES, pivot_screw, sample_screw
from models.features import FEATURE_NAMES
from screwmetric.errors import InvalidInputError
from screwmetric.geometry.grid import face_grid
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
        family_spec("v9")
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


def test_v3_sizes_stay_in_the_spec_and_the_gripper():
    fam = family_spec("v3")
    assert fam.extents_low == (0.01, 0.005, 0.01) and fam.extents_high == (0.35, 0.078, 0.35)
    sides = np.array([cuboid_screws(ChunkSpec("v3", i, 0, 10))[0] for i in range(400)])
    assert np.all(sides >= fam.extents_low) and np.all(sides <= fam.extents_high)
    assert np.all(sides[:, 1] < 0.08)  # the Panda opens 0.08 m
    # The range is used end to end, not a corner of it.
    assert sides[:, 1].min() < 0.007 and sides[:, 1].max() > 0.07
    assert sides[:, [0, 2]].min() < 0.012 and sides[:, [0, 2]].max() > 0.3


def test_v3_is_weighted_toward_thin_and_short_boxes():
    # Half the cuboids get a 5-20 mm jaw side; half get one 10-40 mm side on top of the
    # log-uniform draw (which alone puts ln 4 / ln 35 = 39 % of sides under 40 mm), so about
    # 1 - 0.5 (1 - 0.39)^2 = 81 % have a side under 40 mm. v2 had none of either.
    sides = np.array([cuboid_screws(ChunkSpec("v3", i, 0, 10))[0] for i in range(2000)])
    thin = sides[:, 1] < 0.02
    short = np.minimum(sides[:, 0], sides[:, 2]) < 0.04
    assert abs(thin.mean() - 0.5) < 0.05
    p_log = np.log(4.0) / np.log(35.0)
    assert abs(short.mean() - (1 - 0.5 * (1 - p_log) ** 2)) < 0.05
    assert 0.15 < (thin & short).mean() < 0.6  # both at once too (the domino box)
    # Log-uniform: x is left to it in 3 cuboids of 4 (a quarter get the short side on x), and
    # takes 175-350 mm with probability ln 2 / ln 35, as often as 10-20 mm.
    x = sides[:, 0]
    assert abs(np.mean(x > 0.175) - 0.75 * np.log(2.0) / np.log(35.0)) < 0.03


def test_v3_draws_the_eight_v2_screws():
    for index in range(5):
        _, screws, _ = cuboid_screws(ChunkSpec("v3", index, 0, 10))
        assert tuple(t.family for t in screws) == V2_SCREW_FAMILIES


def test_v3_grid_is_usable_on_small_faces():
    fam = family_spec("v3")
    for extents in ([0.01, 0.005, 0.01], [0.01, 0.0127, 0.35], [0.35, 0.02, 0.35], [0.03, 0.03, 0.028]):
        ext = np.array(extents)
        grid = face_grid(ext, grid_pitch(fam, ext))
        nx, nz = grid.shape
        assert min(nx, nz) >= fam.min_intervals + 1  # at least 4 intervals across the short side
        assert 100 <= nx * nz <= 800
    # v2 keeps its pitch rule: a 40 mm side at about 10 mm pitch.
    v2 = family_spec("v2")
    ext = np.array([0.04, 0.05, 0.32])
    assert grid_pitch(v2, ext) == pytest.approx(np.sqrt(0.04 * 0.32 / 160))


def test_v3_chunk_is_a_pure_function_of_family_seed_index():
    a = generate_chunk(ChunkSpec("v3", 2, 5, 2))
    b = generate_chunk(ChunkSpec("v3", 2, 5, 2))
    for name, values in a["columns"].items():
        if name in ("eta_mean", "label"):  # SOCP values: equal to the solver's tolerance
            np.testing.assert_allclose(values, b["columns"][name], atol=1e-6, err_msg=name)
        else:
            np.testing.assert_array_equal(values, b["columns"][name], err_msg=name)
    extents = cuboid_screws(ChunkSpec("v3", 2, 5, 2))[0]
    np.testing.assert_array_equal([a["columns"][k][0] for k in ("dx", "dy", "dz")], extents)
    # Another index, another seed, or v2 with the same seed and index: another cuboid.
    for other in (ChunkSpec("v3", 3, 5, 2), ChunkSpec("v3", 2, 6, 2), ChunkSpec("v2", 2, 5, 2)):
        assert not np.array_equal(cuboid_screws(other)[0], extents)
    assert set(np.unique(a["columns"]["family"])) == {"v3"}
    assert a["stats"]["groups"] == 8


def test_v3_leaves_out_groups_flatter_than_the_solver_tolerance():
    # On this 15 x 42 x 249 mm box the horizontal screw's etas span 3e-9 N m, under Clarabel's
    # 1e-8: its labels would be solver noise, and v3 drops the group (v1 and v2 keep theirs).
    chunk = generate_chunk(ChunkSpec("v3", 2, 5, 2))
    cols = chunk["columns"]
    assert chunk["stats"]["dropped_groups"] == 1 and "horizontal" not in set(cols["screw_family"])
    for gid in np.unique(cols["group"]):
        eta = cols["eta_mean"][cols["group"] == gid]
        assert eta.max() - eta.min() > SOLVER_TIE
    assert family_spec("v2").equal_range == family_spec("v1").equal_range < 1e-11


def test_family_screw_families():
    assert family_screw_families("v1") == ("pivot",)
    assert family_screw_families("v2") == family_screw_families("v3") == V2_SCREW_FAMILIES
    with pytest.raises(InvalidInputError):
        family_screw_families("v9")
