"""How far out the cloud reaches beside the jaw plane: what an open finger must clear.

A noisy face is a layer a few sigma thick, and a finger sweeping past it towards its contact must
pass outside every point of its footprint (docs/planner.md). :class:`SurfaceEnvelope` bins the
cloud in {O} over the face's ``(x, z)`` and answers, for a batch of finger footprints, the
largest ``|y|`` under each; the binning and the windows are compiled loops
(:mod:`screwmetric.compiled`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import columns, compiled

Array = NDArray[np.float64]

#: Bin edge of :class:`SurfaceEnvelope`, metres.
ENVELOPE_PITCH = 0.004
#: :class:`SurfaceEnvelope` keeps the points within this depth of the box faces, metres.
ENVELOPE_DEPTH = 0.015


@compiled
def _side_maxima(
    x: Array, y: Array, z: Array, lower: Array, nx: int, nz: int, floor: float
) -> tuple[Array, Array]:  # pragma: no cover - compiled
    """The largest ``+y`` and ``-y`` per ``(x, z)`` bin (``-inf``: no point past ``floor`` there).

    Bins of :data:`ENVELOPE_PITCH` from ``lower``, clipped into ``nx x nz``; a point counts on a
    side when it lies more than ``floor`` out on it.
    """
    plus = np.full((nx, nz), -np.inf)
    minus = np.full((nx, nz), -np.inf)
    for k in range(x.shape[0]):
        i = min(max(int((x[k] - lower[0]) / ENVELOPE_PITCH), 0), nx - 1)
        j = min(max(int((z[k] - lower[1]) / ENVELOPE_PITCH), 0), nz - 1)
        if y[k] > floor:
            plus[i, j] = max(plus[i, j], y[k])
        if -y[k] > floor:
            minus[i, j] = max(minus[i, j], -y[k])
    return plus, minus


class SurfaceEnvelope:
    """How far out the cloud reaches on each side of the jaw plane, over the face's ``(x, z)``.

    The cloud in {O} is binned over ``(x, z)`` (:data:`ENVELOPE_PITCH`); each bin keeps its
    largest ``y`` and its smallest. An open finger sweeping the face must pass outside every point
    of its footprint, so :meth:`reach` gives the largest ``|y|`` over axis-aligned rectangles of
    the face (a window's maximum, compiled). Points more than
    :data:`ENVELOPE_DEPTH` inside the faces are left out: a finger's contact is near the face, so
    they cannot reach past it.

    Args:
        local: The cloud in {O}, shape (N, 3), metres.
        half_extents: Half the box's sizes in {O}, shape (3,); the bins cover the face
            ``[-hx, hx] x [-hz, hz]`` (points beyond it fall in the border bins).
    """

    def __init__(self, local: Array, half_extents: Array) -> None:
        self.lower = np.array([-half_extents[0], -half_extents[2]])
        self.shape = (
            max(1, int(np.ceil(2 * half_extents[0] / ENVELOPE_PITCH))),
            max(1, int(np.ceil(2 * half_extents[2] / ENVELOPE_PITCH))),
        )
        # Only the points near the faces can reach past a finger (whose contact is near +-hy); the
        # rest would only lower a bin's maximum below what the contact already reaches.
        floor = max(0.0, float(half_extents[1]) - ENVELOPE_DEPTH)
        x, y, z = columns(local)
        self.plus, self.minus = _side_maxima(  # largest +y and largest -y per bin
            x,
            y,
            z,
            self.lower,
            self.shape[0],
            self.shape[1],
            floor,
        )

    def reach(self, x_lo: Array, x_hi: Array, z_lo: Array, z_hi: Array, y_centre: Array) -> Array:
        """Largest ``|y - y_centre|`` of the points over each rectangle (``-inf`` where none).

        The rectangles ``[x_lo, x_hi] x [z_lo, z_hi]`` are arrays of one shape (for example
        (M, approaches)), metres; each column shares one size (a finger's footprint for one
        approach), so a column's rectangles are windows of the bins of one size, centred on the
        bin of each rectangle's centre (scipy.ndimage's ``maximum_filter`` windows, evaluated at
        those bins only, in a compiled loop). ``y_centre`` broadcasts against them.
        """
        shape = np.shape(x_lo)
        x_lo, x_hi, z_lo, z_hi = (
            np.asarray(a, dtype=np.float64).reshape(shape[0], -1) for a in (x_lo, x_hi, z_lo, z_hi)
        )
        cx = np.clip(((0.5 * (x_lo + x_hi) - self.lower[0]) / ENVELOPE_PITCH).astype(np.int64), 0, self.shape[0] - 1)
        cz = np.clip(((0.5 * (z_lo + z_hi) - self.lower[1]) / ENVELOPE_PITCH).astype(np.int64), 0, self.shape[1] - 1)
        y = np.ascontiguousarray(
            np.broadcast_to(np.asarray(y_centre, dtype=np.float64).reshape(x_lo.shape[0], -1), x_lo.shape)
        )
        widths = np.max(x_hi - x_lo, axis=0, initial=0.0)
        depths = np.max(z_hi - z_lo, axis=0, initial=0.0)
        nx = np.maximum(1, np.ceil(widths / ENVELOPE_PITCH).astype(np.int64) + 1)
        nz = np.maximum(1, np.ceil(depths / ENVELOPE_PITCH).astype(np.int64) + 1)
        return np.asarray(_window_reach(self.plus, self.minus, cx, cz, y, nx, nz).reshape(shape))


@compiled
def _window_reach(
    plus: Array,
    minus: Array,
    cx: NDArray[np.int64],
    cz: NDArray[np.int64],
    y: Array,
    nx: NDArray[np.int64],
    nz: NDArray[np.int64],
) -> Array:  # pragma: no cover - compiled
    """Per rectangle ``(r, c)``: ``max(plus - y, minus + y)`` over the bins of its window.

    Column ``c``'s windows span ``nx[c] x nz[c]`` bins from ``n // 2`` before the centre bin to
    ``(n - 1) // 2`` after it, clipped to the bins (a ``maximum_filter`` of that size, constant
    ``-inf`` outside, read at the centre).
    """
    rows, cols = cx.shape
    out = np.empty((rows, cols))
    for c in range(cols):
        for r in range(rows):
            i0, i1 = max(cx[r, c] - nx[c] // 2, 0), min(cx[r, c] + (nx[c] - 1) // 2 + 1, plus.shape[0])
            j0, j1 = max(cz[r, c] - nz[c] // 2, 0), min(cz[r, c] + (nz[c] - 1) // 2 + 1, plus.shape[1])
            top_plus, top_minus = -np.inf, -np.inf
            for i in range(i0, i1):
                for j in range(j0, j1):
                    top_plus = max(top_plus, plus[i, j])
                    top_minus = max(top_minus, minus[i, j])
            out[r, c] = max(top_plus - y[r, c], top_minus + y[r, c])
    return out
