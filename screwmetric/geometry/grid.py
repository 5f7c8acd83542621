"""Antipodal contact grids on a pair of opposite box faces, in the object frame {O}.

The contact faces are the ``-y`` and ``+y`` faces of a box centred at the origin of {O} with
extents ``(dx, dy, dz)``. Contact ``c_1`` lies on the ``-y`` face with inward normal ``+y`` and
its mirror ``c_2`` on the ``+y`` face with inward normal ``-y``. The grid is regular over the
face's ``(x, z)`` rectangle, corners included, with spacing as close to ``pitch`` as fits.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError

Array = NDArray[np.float64]

#: Inward normals of c_1 (on the -y face) and c_2 (on the +y face), shape (2, 3).
CONTACT_NORMALS = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])


class FaceGrid(NamedTuple):
    """A grid of antipodal contact pairs.

    Attributes:
        xs: Grid coordinates along x, shape (nx,), metres.
        zs: Grid coordinates along z, shape (nz,), metres.
        contacts: Pairs ``(c_1, c_2)`` in {O}, shape (nx * nz, 2, 3); row ``i * nz + j`` is
            ``(xs[i], zs[j])``.
        normals: Inward normals, shape (nx * nz, 2, 3) (the same for every pair).
    """

    xs: Array
    zs: Array
    contacts: Array
    normals: Array

    @property
    def shape(self) -> tuple[int, int]:
        """``(nx, nz)``."""
        return int(self.xs.shape[0]), int(self.zs.shape[0])


def cell_centres(xs: Array, zs: Array, cells: NDArray[np.int64]) -> Array:
    """Centres ``(x, z)`` of the cells ``(ci, cj)`` of a grid with nodes ``xs`` and ``zs``.

    Cell ``(i, j)`` spans the nodes ``xs[i]..xs[i + 1]`` and ``zs[j]..zs[j + 1]``.

    Args:
        xs: Node coordinates along x, shape (nx,), metres.
        zs: Node coordinates along z, shape (nz,), metres.
        cells: Shape (M, 2), ``0 <= ci < nx - 1``, ``0 <= cj < nz - 1``.

    Returns:
        Shape (M, 2), metres.
    """
    ci, cj = cells[:, 0], cells[:, 1]
    return np.stack([0.5 * (xs[ci] + xs[ci + 1]), 0.5 * (zs[cj] + zs[cj + 1])], axis=1)


def all_cells(xs: Array, zs: Array) -> tuple[NDArray[np.int64], NDArray[np.int64], Array]:
    """Every cell of a grid with nodes ``xs`` and ``zs``, ``ci`` major: ``(ci, cj, centres)``.

    Row ``ci * (nz - 1) + cj`` is cell ``(ci, cj)``, its centre as :func:`cell_centres` gives it;
    shapes (M,), (M,) and (M, 2) for ``M = (nx - 1) (nz - 1)``.
    """
    n_x, n_z = xs.shape[0] - 1, zs.shape[0] - 1
    centres = np.empty((n_x * n_z, 2))
    centres[:, 0] = np.repeat(0.5 * (xs[:-1] + xs[1:]), n_z)
    centres[:, 1] = np.tile(0.5 * (zs[:-1] + zs[1:]), n_x)
    return np.repeat(np.arange(n_x), n_z), np.tile(np.arange(n_z), n_x), centres


def face_grid(extents: ArrayLike, pitch: float) -> FaceGrid:
    """Regular antipodal grid over the ``+-y`` faces of a box.

    Args:
        extents: Box sizes ``(dx, dy, dz)`` in {O}, metres, all > 0.
        pitch: Wanted spacing, metres, > 0; the actual spacing is ``d / round(d / pitch)`` per axis
            (at least 2 points per axis).

    Returns:
        The grid.

    Raises:
        InvalidInputError: a non-positive extent or pitch.
    """
    ext = np.asarray(extents, dtype=np.float64)
    if ext.shape != (3,) or not np.all(np.isfinite(ext)) or np.any(ext <= 0):
        raise InvalidInputError(f"extents must be 3 positive numbers, got {ext.tolist()}", field="extents")
    if not (np.isfinite(pitch) and pitch > 0):
        raise InvalidInputError(f"grid pitch must be > 0 m, got {pitch}", field="grid_pitch")
    dx, dy, dz = ext
    xs = np.linspace(-dx / 2, dx / 2, max(2, round(dx / pitch) + 1))
    zs = np.linspace(-dz / 2, dz / 2, max(2, round(dz / pitch) + 1))
    n = xs.shape[0] * zs.shape[0]
    contacts = np.empty((n, 2, 3))  # row i * nz + j: (xs[i], zs[j]), on the -y then the +y face
    contacts[:, :, 0] = np.repeat(xs, zs.shape[0])[:, None]
    contacts[:, 0, 1], contacts[:, 1, 1] = -dy / 2, dy / 2
    contacts[:, :, 2] = np.tile(zs, xs.shape[0])[:, None]
    normals = np.empty((n, 2, 3))
    normals[:] = CONTACT_NORMALS
    return FaceGrid(xs, zs, contacts, normals)
