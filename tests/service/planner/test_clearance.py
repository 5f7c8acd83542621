import numpy as np
import pytest

from service.planner.clearance import SurfaceEnvelope


def test_the_envelope_is_the_outermost_point_over_a_footprint():
    half = np.array([0.05, 0.03, 0.05])
    local = np.array([[0.0, 0.031, 0.0], [0.008, 0.036, 0.03], [0.0, -0.029, 0.0], [-0.04, 0.05, -0.04]])
    env = SurfaceEnvelope(local, half)
    centre = np.array([0.0])
    reach = env.reach(np.array([-0.011]), np.array([0.011]), np.array([-0.009]), np.array([0.045]), centre)
    assert reach[0] == pytest.approx(0.036)  # the point at x = 8 mm is under the finger, the far one is not
    far = env.reach(np.array([-0.05]), np.array([-0.03]), np.array([-0.05]), np.array([-0.03]), centre)
    assert far[0] == pytest.approx(0.05)


def test_the_envelopes_reach_is_the_brute_force_maximum_over_each_window():
    rng = np.random.default_rng(4)
    half = np.array([0.05, 0.03, 0.07])
    local = np.column_stack([rng.uniform(-0.05, 0.05, 3000), rng.normal(0, 0.02, 3000), rng.uniform(-0.07, 0.07, 3000)])
    env = SurfaceEnvelope(local, half)
    pitch, floor = 0.004, 0.03 - 0.015  # ENVELOPE_PITCH, half y - ENVELOPE_DEPTH
    ix = np.clip(((local[:, 0] + half[0]) / pitch).astype(int), 0, env.shape[0] - 1)
    iz = np.clip(((local[:, 2] + half[2]) / pitch).astype(int), 0, env.shape[1] - 1)
    cx = rng.uniform(-0.06, 0.06, (40, 1))
    cz = rng.uniform(-0.08, 0.08, (40, 1))
    widths = np.array([0.022, 0.054, 0.009])  # one footprint size per column
    depths = np.array([0.054, 0.022, 0.022])
    y0 = rng.normal(0, 0.005, (40, 1))
    got = env.reach(cx - widths / 2, cx + widths / 2, cz - depths / 2, cz + depths / 2, y0)
    for c in range(3):
        nx, nz = int(np.ceil(widths[c] / pitch)) + 1, int(np.ceil(depths[c] / pitch)) + 1
        for r in range(40):
            bx = int(np.clip((cx[r, 0] + half[0]) / pitch, 0, env.shape[0] - 1))
            bz = int(np.clip((cz[r, 0] + half[2]) / pitch, 0, env.shape[1] - 1))
            # the window of a maximum filter of size (nx, nz) centred on the bin (bx, bz)
            inside = (
                (ix >= bx - nx // 2) & (ix <= bx + (nx - 1) // 2) & (iz >= bz - nz // 2) & (iz <= bz + (nz - 1) // 2)
            )
            plus = local[inside & (local[:, 1] > floor), 1]
            minus = -local[inside & (-local[:, 1] > floor), 1]
            best = max(
                plus.max() - y0[r, 0] if plus.size else -np.inf, minus.max() + y0[r, 0] if minus.size else -np.inf
            )
            assert got[r, c] == best
