"""Finger contacts on the measured surface (DESIGN.md section 2, step 1b; issue #10).

The grid puts a cell's contact pair on the box faces, ``y = -+w/2`` in {O}. A real object is not
its box: a cylinder's surface at a cell off its axis is well inside the box face, a dented box is
inside it, and the box of a noisy cloud is only as good as its fit. The fingers close along y
and stop where they meet the object, so the contact of a cell on each side is where the cloud's
outer surface is there:

* the points of the cell on that side (``y < 0`` for finger 1, ``y > 0`` for finger 2), less
  those within ``band`` of the box's other faces (the top, the bottom, the +-x ends: their points
  project into the border cells but are not what the finger touches), are ranked by how far out
  they are, ``o = -+y``;
* ``o_10`` is the 10th percentile from the outside (the outermost strays and noise tail skip it);
* the surface is the median ``o`` of the points at least as far out as ``o_10 - band``, with
  ``band = max(BAND_MIN, BAND_SIGMAS * noise)``: the outer layer of points, so a top face's points
  that also project into a cell of the top row barely move it, and the median of a noisy layer
  sits on its centre (under 0.1 sigma off at sigma = 1 mm).

A side with fewer than :data:`MIN_POINTS` points in the cell (that face unseen) takes the mirror
of the other side's contact in the mid-plane, ``y = 0`` of {O} (the box is symmetric about it, and
so is a body of revolution standing on its axis: an unseen far side of a can is as far out as the
near side), or the box face when neither side is seen. The contact normals stay the box's
(``+-y``): the fingers' pads are parallel. A noisy face is a layer a few sigma thick: the open
fingers must pass outside all of it, not just outside its centre, which :class:`SurfaceEnvelope`
measures over a finger's footprint
(:mod:`service.planner.clearance`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import columns, compiled
from screwmetric.geometry.grid import cell_centres

Array = NDArray[np.float64]

#: The surface layer reaches at least this far in from the 10th-percentile point, metres ...
BAND_MIN = 0.004
#: ... or this many noise standard deviations.
BAND_SIGMAS = 3.0
#: Fraction of a cell's points (from the outside) that may lie beyond the layer's anchor.
OUTER_FRACTION = 0.1
#: Points a side of a cell needs for a measured contact.
MIN_POINTS = 3


def layer_band(noise: float | None) -> float:
    """How deep a surface's outer layer reaches, metres: ``max(BAND_MIN, BAND_SIGMAS * noise)`` (module docstring)."""
    return BAND_MIN if noise is None else max(BAND_MIN, BAND_SIGMAS * noise)


class CellContacts(NamedTuple):
    """The finger contacts of some cells, in {O}.

    Attributes:
        contacts: ``(c_1, c_2)`` per cell, shape (M, 2, 3), metres: x and z at the cell centre,
            y on the measured surface (or the box face).
        measured: Whether each contact came from the cloud, shape (M, 2).
    """

    contacts: Array
    measured: NDArray[np.bool_]

    @property
    def widths(self) -> Array:
        """Distance between the two contacts, shape (M,), metres."""
        return np.asarray(self.contacts[:, 1, 1] - self.contacts[:, 0, 1], dtype=np.float64)


class FaceCloud(NamedTuple):
    """The cloud on one face pair's grid: what the contacts are measured from.

    Attributes:
        local: The cloud in {O}, shape (N, 3), metres.
        point_cells: Each point's cell ``(ci, cj)``, shape (N, 2).
        xs: Grid node coordinates along x, shape (nx,), metres.
        zs: Grid node coordinates along z, shape (nz,), metres.
        half_extents: Half the box's sizes in {O}, shape (3,), metres (``half_extents[1]`` is the
            fallback contact).
        noise: The depth noise the box fit measured, metres (widens the layer), or ``None``.
    """

    local: Array
    point_cells: NDArray[np.int64]
    xs: Array
    zs: Array
    half_extents: Array
    noise: float | None = None


@compiled
def outer_surface(ordered: Array, band: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """The rule of the module docstring on a group's outward distances sorted in ascending order.

    The anchor is the :data:`OUTER_FRACTION` point from the outside, the layer the points at least
    as far out as the anchor less ``band``, the surface the layer's median outward distance. The
    cells' compiled kernel (:func:`_layer_surface`) measures the same rule on many groups at once.

    Args:
        ordered: How far out each point is along the finger's outward direction, ascending,
            shape (n,), metres, ``n >= 1``.
        band: The layer's depth, metres.

    Returns:
        ``(surface, floor)``: the outward distance of the surface, metres, and how far out a point
        must be to lie in the layer.
    """
    n = ordered.shape[0]
    floor = ordered[n - 1 - int(np.floor(OUTER_FRACTION * (n - 1)))] - band
    first = n - 1
    while first > 0 and ordered[first - 1] >= floor:
        first -= 1
    size = n - first
    middle = first + size // 2
    surface = ordered[middle] if size % 2 else 0.5 * (ordered[middle - 1] + ordered[middle])
    return float(surface), float(floor)


@compiled
def _layer_surface(v: Array, g: int, band: float) -> float:  # pragma: no cover - compiled
    """The surface of one group from its points' ``v = -outward`` (sorted here, in place).

    ``v`` is ordered by the key ``g * 4 + v`` (outermost first; ``v`` lies in (-1, 0] m, so the
    key orders like ``(group, v)``); the anchor is the :data:`OUTER_FRACTION` point, the layer the
    points whose key is at most the anchor's plus ``band``, and the surface the median of the
    layer, as an outward distance. ``v`` holds at least one point.
    """
    n = v.shape[0]
    if n <= 64:  # insertion sort, in place: faster than a general sort on a cell's few points
        for i in range(1, n):
            x, j = v[i], i - 1
            while j >= 0 and v[j] > x:
                v[j + 1] = v[j]
                j -= 1
            v[j + 1] = x
    else:
        v.sort()  # in place; g * 4 + v is then in order too (adding a constant keeps the order)
    limit = g * 4.0 + v[int(np.floor(OUTER_FRACTION * (n - 1)))] + band
    layer = 0
    while layer < n and g * 4.0 + v[layer] <= limit:
        layer += 1
    layer = max(layer, 1)
    return float(-0.5 * (v[(layer - 1) // 2] + v[layer // 2]))


@compiled
def _side_surfaces(
    x: Array,
    y: Array,
    z: Array,
    ci: NDArray[np.int64],
    cj: NDArray[np.int64],
    lookup: NDArray[np.int64],
    n_z: int,
    x_in: float,
    z_in: float,
    band: float,
) -> tuple[Array, NDArray[np.bool_]]:  # pragma: no cover - compiled
    """Both sides' outer surfaces of the queried cells, shapes (M, 2) (side 0: ``y < 0``).

    A point counts for the query ``lookup[ci * n_z + cj]`` (``-1``: none) when it lies within
    ``x_in`` and ``z_in`` of the mid-plane's centre (away from the other faces), on its side of
    the jaw plane, at ``|y|`` out. Each (query, side) is a bucket, filled in two passes over the
    points, and measured by :func:`_layer_surface` (the query's index is the group).
    """
    m = int(lookup.max()) + 1
    bucket = np.empty(x.shape[0], np.int64)
    counts = np.zeros(2 * m + 1, np.int64)
    for k in range(x.shape[0]):
        q = lookup[ci[k] * n_z + cj[k]]
        b = -1
        if q >= 0 and abs(x[k]) < x_in and abs(z[k]) < z_in:
            if y[k] < 0.0:
                b = 2 * q
            elif y[k] > 0.0:
                b = 2 * q + 1
        bucket[k] = b
        if b >= 0:
            counts[b + 1] += 1
    starts = np.cumsum(counts)
    fill = starts[:-1].copy()
    values = np.empty(starts[-1])
    for k in range(x.shape[0]):
        b = bucket[k]
        if b >= 0:
            values[fill[b]] = -abs(y[k])
            fill[b] += 1
    surfaces = np.full((m, 2), np.nan)
    seen = np.zeros((m, 2), np.bool_)
    for q in range(m):
        for side in range(2):
            a, n = starts[2 * q + side], starts[2 * q + side + 1] - starts[2 * q + side]
            if n >= MIN_POINTS:
                surfaces[q, side] = _layer_surface(values[a : a + n], q, band)
                seen[q, side] = True
    return surfaces, seen


def cell_contacts(face: FaceCloud, cells: NDArray[np.int64]) -> CellContacts:
    """Finger contacts of ``cells`` on the measured surface (module docstring).

    Args:
        face: The cloud on the face pair's grid.
        cells: The cells asked for, ``(ci, cj)``, shape (M, 2).

    Returns:
        The contacts, shape (M, 2, 3), and which were measured.
    """
    local, point_cells, xs, zs, half_extents, noise = face
    m = cells.shape[0]
    half_y = float(half_extents[1])
    n_z = zs.shape[0] - 1
    centre = cell_centres(xs, zs, cells)
    contacts = np.empty((m, 2, 3))
    contacts[:, :, 0] = centre[:, None, 0]
    contacts[:, :, 2] = centre[:, None, 1]
    contacts[:, 0, 1], contacts[:, 1, 1] = -half_y, half_y
    measured = np.zeros((m, 2), dtype=bool)
    if m == 0 or local.shape[0] == 0:
        return CellContacts(contacts, measured)
    lookup = np.full((xs.shape[0] - 1) * n_z, -1, dtype=np.int64)
    lookup[cells[:, 0] * n_z + cells[:, 1]] = np.arange(m)
    band = layer_band(noise)
    x, y, z = columns(local)
    ci, cj = columns(point_cells)
    surfaces, seen = _side_surfaces(
        x,
        y,
        z,
        ci,
        cj,
        lookup,
        n_z,
        float(half_extents[0]) - band,
        float(half_extents[2]) - band,
        band,
    )
    for side, sign in ((0, -1.0), (1, 1.0)):
        ok = seen[:, side]
        contacts[ok, side, 1] = sign * np.minimum(surfaces[ok, side], half_y + band)
        measured[:, side] = ok
    for side in (0, 1):  # one side seen: the other is its mirror
        mirror = ~measured[:, side] & measured[:, 1 - side]
        contacts[mirror, side, 1] = -contacts[mirror, 1 - side, 1]
    return CellContacts(contacts, measured)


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
    return CellContacts(measured.contacts[index], measured.measured[index]), slopes
