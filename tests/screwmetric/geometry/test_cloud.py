import numpy as np
import pytest

from screwmetric.errors import CloudFormatError, InvalidPointsError, TooFewPointsError
from screwmetric.geometry.cloud import PointCloud, validate_points
from screwmetric.geometry.cloud_io import load_cloud, save_cloud


def test_validate_points_accepts_and_refuses(rng):
    pts = rng.uniform(-1, 1, (60, 3))
    assert validate_points(pts, min_points=50).shape == (60, 3)
    with pytest.raises(TooFewPointsError):
        validate_points(pts[:49], min_points=50)
    with pytest.raises(TooFewPointsError):
        validate_points(np.zeros((0, 3)))
    with pytest.raises(TooFewPointsError):
        validate_points([])
    with pytest.raises(InvalidPointsError):
        validate_points(rng.uniform(size=(60, 2)))
    with pytest.raises(InvalidPointsError):
        validate_points([["a", "b", "c"]])
    bad = pts.copy()
    bad[7, 1] = np.nan
    with pytest.raises(InvalidPointsError, match="row 7"):
        validate_points(bad)
    bad[7, 1] = np.inf
    with pytest.raises(InvalidPointsError):
        validate_points(bad)


@pytest.mark.parametrize("suffix", [".ply", ".pcd", ".xyz", ".npy"])
@pytest.mark.parametrize("with_colors", [True, False])
def test_round_trip_every_format(tmp_path, rng, suffix, with_colors):
    pts = rng.uniform(-1, 1, (100, 3))
    colors = rng.uniform(0, 1, (100, 3)) if with_colors else None
    path = save_cloud(tmp_path / f"cloud{suffix}", PointCloud(pts, colors))
    back = load_cloud(path)
    np.testing.assert_allclose(back.points, pts, atol=1e-8)
    if with_colors:
        assert back.colors is not None
        # PLY/PCD store 8-bit colour.
        np.testing.assert_allclose(back.colors, colors, atol=1 / 255 + 1e-9)
    else:
        assert back.colors is None


def test_xyz_with_255_colours(tmp_path):
    path = tmp_path / "c.xyz"
    path.write_text("0 0 0 255 0 0\n1 1 1 0 128 255\n")
    cloud = load_cloud(path)
    np.testing.assert_allclose(cloud.colors, [[1, 0, 0], [0, 128 / 255, 1]])


def test_real_clouds_load(real_clouds_dir):
    for name, count in (("cheezit_cracker_box.ply", 2436), ("domino_sugar_box.ply", 1209)):
        cloud = load_cloud(real_clouds_dir / name)
        assert cloud.points.shape == (count, 3)
        assert cloud.colors is not None and cloud.colors.shape == (count, 3)
        assert np.isfinite(cloud.points).all()
    # The README's extents (axis-aligned, metres).
    cloud = load_cloud(real_clouds_dir / "cheezit_cracker_box.ply")
    np.testing.assert_allclose(np.ptp(cloud.points, axis=0), [0.123, 0.182, 0.208], atol=1e-3)


def test_bad_files_raise_cloud_format_error(tmp_path):
    with pytest.raises(CloudFormatError, match="no such file"):
        load_cloud(tmp_path / "missing.ply")
    with pytest.raises(CloudFormatError, match="unsupported"):
        load_cloud(tmp_path / "cloud.obj")
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"not a ply at all\x00\x01")
    with pytest.raises(CloudFormatError):
        load_cloud(garbage)
    text = tmp_path / "bad.xyz"
    text.write_text("1 2\n3 4\n")
    with pytest.raises(CloudFormatError):
        load_cloud(text)
    pickled = tmp_path / "obj.npy"
    np.save(pickled, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(CloudFormatError):
        load_cloud(pickled)


def test_clouds_are_stored_by_column_and_take_rows_is_indexing(rng):
    """The planner's clouds are Fortran-ordered (docs/planner.md: per-axis work on contiguous columns)."""
    from screwmetric.geometry.cloud import take_rows

    raw = rng.normal(size=(500, 3)).astype(np.float32)  # C order, as a binary request arrives
    pts = validate_points(raw)
    assert pts.flags.f_contiguous and pts.dtype == np.float64
    np.testing.assert_array_equal(pts, raw.astype(np.float64))
    rows = rng.choice(500, size=120, replace=False)
    mask = np.zeros(500, dtype=bool)
    mask[rows] = True
    for picked, reference in ((take_rows(pts, rows), raw[rows]), (take_rows(pts, mask), raw[mask])):
        assert picked.flags.f_contiguous
        np.testing.assert_array_equal(picked, reference.astype(np.float64))


@pytest.mark.parametrize("n_faces", [0, 5000])
def test_principal_thickness_of_a_turned_box_is_its_sides(rng, n_faces):
    """A box's corners (and points inside it) span its sides along its own axes, largest first."""
    from scipy.spatial.transform import Rotation

    from screwmetric.geometry.cloud import principal_thickness

    extents = np.array([0.1, 0.3, 0.02])
    corners = (np.array([[(i >> b) & 1 for b in range(3)] for i in range(8)]) - 0.5) * extents
    inside = rng.uniform(-0.5, 0.5, (n_faces, 3)) * extents  # a solid box's points
    rotation = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    points = validate_points(np.concatenate([corners, inside]) @ rotation.T + [0.4, -0.2, 0.9])
    if n_faces == 0:  # every point enters; the covariance's axes are the box's
        np.testing.assert_allclose(principal_thickness(points), [0.3, 0.1, 0.02], atol=1e-12)
    else:  # a stride of the points, whose axes the sample tilts a little: the sides to within 10 %
        np.testing.assert_allclose(principal_thickness(points), [0.3, 0.1, 0.02], rtol=0.1)
