import numpy as np

from service.planner.collision import OccupancyGrid
from service.planner.gripper import PANDA, box_corners, hand_boxes, points_in_hand


def test_box_queries_never_miss_a_point(rng):
    half = np.array([0.08, 0.03, 0.1])
    points = rng.uniform(-half, half, (3000, 3))
    grid = OccupancyGrid(points, -half, half, 0.004)
    for _ in range(300):
        lo = rng.uniform(-0.15, 0.15, 3)
        hi = lo + rng.uniform(0.0, 0.08, 3)
        exact = int(np.all((points >= lo) & (points <= hi), axis=1).sum())
        counted = grid.count_in_box(lo, hi)
        assert counted >= exact  # conservative
        if exact == 0 and counted > 0:  # only points within one voxel of the box may add
            grown = np.all((points >= lo - 0.0041) & (points <= hi + 0.0041), axis=1).sum()
            assert grown > 0


def test_fingers_beside_a_face_do_not_collide():
    half = np.array([0.08, 0.03, 0.1])
    face = np.column_stack([np.linspace(-0.08, 0.08, 50), np.full(50, 0.03), np.linspace(-0.1, 0.1, 50)])
    grid = OccupancyGrid(face, -half, half, 0.004)
    # A finger 3 mm beyond the +y face: no voxel of the grid lies there.
    assert grid.count_in_box(np.array([-0.01, 0.033, -0.05]), np.array([0.01, 0.046, 0.05])) == 0
    assert grid.count_in_box(np.array([-0.01, 0.029, -0.05]), np.array([0.01, 0.046, 0.05])) > 0


def test_hand_boxes_geometry():
    palm, left, right = hand_boxes(PANDA, 0.07)
    assert left.lo[1] == 0.035 and right.hi[1] == -0.035  # fingers' inner faces at +-opening/2
    assert palm.hi[2] == -PANDA.finger_depth  # the palm face 4.5 cm behind the TCP
    assert box_corners(palm).shape == (8, 3)
    # A point between the fingers is free; one inside the palm is not.
    inside = points_in_hand(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.06]]), [palm, left, right])
    assert inside.tolist() == [False, True]


def test_the_integral_volume_is_numpys_cumulative_sum(rng):
    half = np.array([0.05, 0.03, 0.07])
    points = rng.uniform(-1.3 * half, 1.3 * half, (2000, 3))  # some outside: clipped into the border voxels
    grid = OccupancyGrid(points, -half, half, 0.004)
    idx = np.clip(np.floor((points + half) / grid.size).astype(int), 0, grid.counts - 1)
    occupancy = np.zeros(tuple(grid.counts), dtype=int)
    np.add.at(occupancy, tuple(idx.T), 1)
    expected = np.zeros(tuple(grid.counts + 1), dtype=int)
    expected[1:, 1:, 1:] = occupancy.cumsum(0).cumsum(1).cumsum(2)
    np.testing.assert_array_equal(grid.integral, expected)
