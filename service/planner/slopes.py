"""How steeply the measured surface leans against the pads, from the cells' contacts (issue #10).

A finger pad presses along ``y`` of {O}; it holds where the surface's normal lies inside its
friction cone. :func:`contacts_and_slopes` measures a face pair's cells
(:func:`~service.planner.contacts.cell_contacts`) and their neighbours and gives each side's slope
from the neighbours' contacts: the poses skip a cell whose surface leans past ``atan(mu)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import columns, compiled
from screwmetric.geometry.grid import cell_centres
from service.planner.contacts import CellContacts, FaceCloud, cell_contacts

Array = NDArray[np.float64]


@compiled
def _lean(centre: float, before: float, after: float, pitch: float) -> float:  # pragma: no cover - compiled
    """``|dy/ds|`` at a cell from its neighbours' ``y`` (NaN: not measured), 0 when none is.

    The central difference, else the forward one, else the backward one (one-sided at an edge).
    """
    slope = (after - before) / (2.0 * pitch)
    if not np.isfinite(slope):
        slope = (after - centre) / pitch
        if not np.isfinite(slope):
            slope = (centre - before) / pitch
    return abs(slope) if np.isfinite(slope) else 0.0


@compiled
def _slopes(
    y: Array,
    near_rows: NDArray[np.int64],
    centres: Array,
    ci: NDArray[np.int64],
    cj: NDArray[np.int64],
    pitch_x: float,
    pitch_z: float,
) -> Array:  # pragma: no cover - compiled
    """The slopes of :func:`contacts_and_slopes` (its docstring) for the cells ``(ci, cj)``, shape (M, 2).

    ``y``: each side's measured contact on the (x, z) grid with one cell of NaN padding, shape
    (nx + 1, nz + 1, 2) (NaN where not measured); ``near_rows``: the rows measured (sorted), the
    cells' own rows among them; ``centres``: the cells' centres along x, shape (nx - 1,).

    Along x, per row and side: the difference slope of each cell, and at least twice the
    steepest secant of ``|y|`` from the row's crest (the measured cell nearest ``x = 0``, the
    first on a tie) out to the cell (a secant that rises past the crest counts 0). Along z, the
    difference slope of the cell itself; the slope is the larger.
    """
    n_x, n_z = y.shape[0] - 2, y.shape[1] - 2
    propagated = np.zeros((n_x, n_z, 2))  # along x, for the rows of near_rows
    for row in near_rows:
        g = row + 1
        for s in range(2):
            crest, nearest = -1, np.inf
            for i in range(n_x):
                propagated[i, row, s] = _lean(y[i + 1, g, s], y[i, g, s], y[i + 2, g, s], pitch_x)
                if np.isfinite(y[i + 1, g, s]) and abs(centres[i]) < nearest:
                    crest, nearest = i, abs(centres[i])
            if crest < 0:  # nothing measured on this side of the row
                continue
            top = abs(y[crest + 1, g, s])
            for step in (1, -1):  # outwards from the crest, to the right, then to the left
                steepest, i = 0.0, crest
                while 0 <= i < n_x:
                    span = abs(centres[i] - centres[crest])
                    if span > 0.0:
                        secant = 2.0 * (top - abs(y[i + 1, g, s])) / span
                        if np.isfinite(secant):
                            steepest = max(steepest, secant)
                    propagated[i, row, s] = max(propagated[i, row, s], steepest)
                    i += step
    out = np.empty((ci.shape[0], 2))
    for k in range(ci.shape[0]):
        i, j = ci[k] + 1, cj[k] + 1
        for s in range(2):
            out[k, s] = max(propagated[ci[k], cj[k], s], _lean(y[i, j, s], y[i, j - 1, s], y[i, j + 1, s], pitch_z))
    return out


def contacts_and_slopes(face: FaceCloud, cells: NDArray[np.int64]) -> tuple[CellContacts, Array]:
    """The cells' contacts and how steeply the measured surface leans against the jaw plane there.

    One measurement (:func:`cell_contacts`) of the cells' rows and their neighbours above and
    below gives both. A finger pad presses along ``y``; it holds where the surface's normal lies
    inside its friction cone, i.e. where the surface is within ``atan(mu)`` of parallel to the pad.

    * The slope of a side at cell ``(i, j)`` is the largest of ``|dy/dx|`` and ``|dy/dz|`` by
      central differences of the measured contacts of the neighbouring cells (one-sided at an
      edge; 0 where no neighbour is measured). On a can of radius ``r`` it is
      ``x / sqrt(r^2 - x^2)``: past 0.3 (a Panda finger's friction) 10 mm off the axis of a 7 cm
      can.
    * Across the face (along x) a body's section is convex (a box's, a can's, a bottle's): its
      surface leans more and more from its crest outwards. So along each row the slope of a side
      is at least twice the steepest secant from the row's crest (the measured cell nearest the
      box's mid-plane ``x = 0``) to a cell between (twice: a circle's tangent at ``x`` leans twice
      its secant from the crest). A depth camera sees a can's flank edge-on, and there its few
      points (flying pixels at the silhouette, mixed with the background) can pass for a flat
      face; the cells between it and the crest, seen face-on, say how steep the flank is.
    * A flank with too few points to measure (:attr:`~service.planner.contacts.CellContacts.flank`:
      neither side measured, its few side points all more than a band inside the box faces) leans
      without bound: the pads have no surface there to hold on, only the box's guess.

    Args:
        face: The cloud on the face pair's grid.
        cells: The cells asked for, shape (M, 2).

    Returns:
        The contacts of ``cells``, and shape (M, 2): the slope of each side (finger 1, finger 2),
        dimensionless.
    """
    m = cells.shape[0]
    if m == 0:
        return cell_contacts(face, cells), np.zeros((0, 2))
    xs, zs = face.xs, face.zs
    n_x, n_z = xs.shape[0] - 1, zs.shape[0] - 1
    rows = np.unique(cells[:, 1])
    near_rows = np.unique(np.concatenate([rows - 1, rows, rows + 1]))
    near_rows = near_rows[(near_rows >= 0) & (near_rows < n_z)]
    # Every cell of those rows: the x neighbours and each row's crest; the rows above and below
    # give the z neighbours.
    ci, cj = np.meshgrid(np.arange(n_x), near_rows, indexing="ij")
    query = np.stack([ci.reshape(-1), cj.reshape(-1)], axis=1)
    measured = cell_contacts(face, query)
    # y of each side on a dense (x, z) grid, NaN where not measured; one cell of NaN padding
    y = np.full((n_x + 2, n_z + 2, 2), np.nan)
    seen = measured.measured
    yq = np.where(seen, measured.contacts[:, :, 1], np.nan)
    y[query[:, 0] + 1, query[:, 1] + 1] = yq
    pitch_x, pitch_z = float(xs[1] - xs[0]), float(zs[1] - zs[0])
    centres = cell_centres(xs, zs, np.stack([np.arange(n_x), np.zeros(n_x, dtype=np.int64)], axis=1))[:, 0]
    ci, cj = columns(cells)
    slopes = _slopes(y, near_rows, centres, ci, cj, pitch_x, pitch_z)
    row_of = np.searchsorted(near_rows, cells[:, 1])
    index = cells[:, 0] * near_rows.shape[0] + row_of  # row in ``query`` (meshgrid order: x major)
    flank = measured.flank[index]
    slopes[flank] = np.inf  # a flank seen edge-on: leaning away from the jaws by all that was seen of it
    return CellContacts(measured.contacts[index], measured.measured[index], flank), slopes
