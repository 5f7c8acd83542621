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
* ``o_10`` is the 10th percentile from the outside (the outermost strays and noise tail skip it),
  but never the outermost point of a side with more than one (:func:`anchor_rank`);
* the surface is the median ``o`` of the points at least as far out as ``o_10 - band``, with
  ``band = max(BAND_MIN, BAND_SIGMAS * noise)``: the outer layer of points, so a top face's points
  that also project into a cell of the top row barely move it, and the median of a noisy layer
  sits on its centre (under 0.1 sigma off at sigma = 1 mm).

A side with fewer than :data:`MIN_POINTS` points in the cell (that face unseen) takes the mirror
of the other side's contact in the mid-plane, ``y = 0`` of {O} (the box is symmetric about it, and
so is a body of revolution standing on its axis: an unseen far side of a can is as far out as the
near side), or the box face when neither side is seen, but for one case. A can's flank is seen
edge-on, and in its top row (just below the rim) neither side has a point: what the camera saw
there is the can's top, whose points the rule above leaves out as another face's. The fingers
close until they meet the can, and the top's rim says where that is: so where neither side of a
cell is seen, its points on the top face (within ``band`` of it, not of the ends) give both
contacts, at ``+-`` the farther side's outermost ``|y|``, when each side holds enough of them for
its outermost to lie near the edge (``2 half_y / band``, ``half_y`` half the jaw side) and lies
more than ``band`` inside the box face, the two within ``band`` of each other: a body's
section there, narrower than its box (on a can ``sqrt(r^2 - x^2)`` at the cell's inner edge). A
box's top reaches its faces, a top seen only in part reaches one face and not the other, a sparse
top has too few points to say, and strays reach past the faces; each of those keeps the box
faces. Where the top does not say either, a cell whose sides hold a point or two, none within
``band`` of the box faces, is a body's **flank** seen edge-on (``CellContacts.flank``): the
surface there is inside the box and leans away from the jaws by all that was seen of it (a cup's
outer column 21-32 mm off its axis, three points 8-12 mm inside its box), too sparse to measure;
:func:`~service.planner.slopes.contacts_and_slopes` gives it no footing. A face has its points at
the face, so a sparse cell of a box is no flank. The contact normals stay the box's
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
#: Fraction of a cell's points (from the outside) that may lie beyond the layer's anchor ...
OUTER_FRACTION = 0.1
#: ... and how many at least, of a group with more points than that (:func:`anchor_rank`).
OUTER_SKIP = 1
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
        flank: Whether the cell is a body's flank seen edge-on, shape (M,): neither side
            measured, yet every point on its sides lies more than the layer band inside the box
            faces (module docstring). Its contacts are the box faces', where the body is not.
    """

    contacts: Array
    measured: NDArray[np.bool_]
    flank: NDArray[np.bool_]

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
def anchor_rank(n: int) -> int:  # pragma: no cover - compiled
    """How many of a group's ``n >= 1`` points lie beyond its layer's anchor, counted from the outside.

    ``floor(OUTER_FRACTION (n - 1))``, but at least :data:`OUTER_SKIP` (and at most ``n - 1``):
    below 11 points the 10th percentile from the outside is the outermost point itself, and a
    single stray there (a flying pixel at a can's silhouette, 6 mm outside the flank it lies by)
    would make the layer of itself alone. One point skipped moves a face's anchor about one noise
    sigma in, and the layer's median, reaching ``band`` further in, hardly at all.
    """
    return min(n - 1, max(OUTER_SKIP, int(np.floor(OUTER_FRACTION * (n - 1)))))


@compiled
def outer_surface(ordered: Array, band: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """The rule of the module docstring on a group's outward distances sorted in ascending order.

    The anchor is the :func:`anchor_rank`-th point from the outside, the layer the points at least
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
    floor = ordered[n - 1 - anchor_rank(n)] - band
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
    key orders like ``(group, v)``); the anchor is the :func:`anchor_rank`-th point, the layer the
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
    limit = g * 4.0 + v[anchor_rank(n)] + band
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
) -> tuple[Array, NDArray[np.bool_], Array]:  # pragma: no cover - compiled
    """Both sides' outer surfaces of the queried cells, shapes (M, 2) (side 0: ``y < 0``).

    A point counts for the query ``lookup[ci * n_z + cj]`` (``-1``: none) when it lies within
    ``x_in`` and ``z_in`` of the mid-plane's centre (away from the other faces), on its side of
    the jaw plane, at ``|y|`` out. Each (query, side) is a bucket, filled in two passes over the
    points, and measured by :func:`_layer_surface` (the query's index is the group).

    Returns:
        ``(surfaces, seen, outermost)``: the surfaces (NaN where unseen), whether each side holds
        :data:`MIN_POINTS`, and each bucket's outermost ``|y|`` (0 where it holds no point).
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
    outermost = np.zeros((m, 2))
    for k in range(x.shape[0]):
        b = bucket[k]
        if b >= 0:
            values[fill[b]] = -abs(y[k])
            fill[b] += 1
            outermost[b // 2, b % 2] = max(outermost[b // 2, b % 2], abs(y[k]))
    surfaces = np.full((m, 2), np.nan)
    seen = np.zeros((m, 2), np.bool_)
    for q in range(m):
        for side in range(2):
            a, n = starts[2 * q + side], starts[2 * q + side + 1] - starts[2 * q + side]
            if n >= MIN_POINTS:
                surfaces[q, side] = _layer_surface(values[a : a + n], q, band)
                seen[q, side] = True
    return surfaces, seen, outermost


def _top_section(
    y: Array, query: NDArray[np.int64], unseen: NDArray[np.bool_], half_y: float, band: float
) -> tuple[Array, NDArray[np.bool_]]:
    """Where the top face says a body's section lies inside its box: the cells of the module docstring's last rule.

    Args:
        y: The points' ``y`` in {O}, shape (N,), metres.
        query: Each top-face point's query (``-1``: none, or not a top-face point), shape (N,).
        unseen: The queries whose two sides are unseen, shape (M,).
        half_y: Half the box's jaw side, metres.
        band: The layer band, metres.

    Returns:
        The section's reach ``|y|``, shape (M,) (NaN where not found), and where it is found: each
        side holds at least ``2 half_y / band`` top points (so that its outermost lies within half
        a band of the edge of a face sampled evenly, a can's top or a box's), each side's outermost
        ``|y|`` lies more than ``band`` inside the box face, and the two lie within ``band`` of
        each other; the reach is the farther side's.
    """
    m = unseen.shape[0]
    pick = query >= 0
    pick[pick] = unseen[query[pick]]
    group = 2 * query[pick] + (y[pick] > 0.0)  # (query, side)
    count = np.bincount(group, minlength=2 * m).reshape(m, 2)
    sides = np.zeros(2 * m)  # a group without points stays 0 (and is not found: too few)
    np.maximum.at(sides, group, np.abs(y[pick]))
    sides = sides.reshape(m, 2)
    enough = max(MIN_POINTS, int(np.ceil(2.0 * half_y / band)))
    found = unseen & (count >= enough).all(axis=1)
    found &= (sides.max(axis=1) < half_y - band) & (np.abs(sides[:, 0] - sides[:, 1]) <= band)
    return np.where(found, sides.max(axis=1), np.nan), found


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
        return CellContacts(contacts, measured, np.zeros(m, dtype=bool))
    lookup = np.full((xs.shape[0] - 1) * n_z, -1, dtype=np.int64)
    lookup[cells[:, 0] * n_z + cells[:, 1]] = np.arange(m)
    band = layer_band(noise)
    x, y, z = columns(local)
    ci, cj = columns(point_cells)
    x_in, z_in = float(half_extents[0]) - band, float(half_extents[2]) - band  # clear of the other faces
    surfaces, seen, outermost = _side_surfaces(x, y, z, ci, cj, lookup, n_z, x_in, z_in, band)
    unseen = np.asarray(~seen.any(axis=1), dtype=np.bool_)
    flank = np.zeros(m, dtype=bool)
    if unseen.any():  # neither side seen: the top face may still say where the body is (module docstring)
        on_top = (np.abs(x) < x_in) & (z >= z_in)
        query = np.where(on_top, lookup[ci * n_z + cj], -1)
        reach, found = _top_section(y, query, unseen, half_y, band)
        surfaces[found], seen[found] = reach[found, None], True
        # ... and where it does not, a few side points all well inside the faces are a flank seen edge-on
        reach_in = outermost.max(axis=1)
        flank = unseen & ~found & (reach_in > 0.0) & (reach_in < half_y - band)
    for side, sign in ((0, -1.0), (1, 1.0)):
        ok = seen[:, side]
        contacts[ok, side, 1] = sign * np.minimum(surfaces[ok, side], half_y + band)
        measured[:, side] = ok
    for side in (0, 1):  # one side seen: the other is its mirror
        mirror = ~measured[:, side] & measured[:, 1 - side]
        contacts[mirror, side, 1] = -contacts[mirror, 1 - side, 1]
    return CellContacts(contacts, measured, flank)
