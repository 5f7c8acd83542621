"""The conic program of the fast path: its sparsity pattern, cones and the environment's entries.

Clarabel solves ``min 1/2 x'Px + q'x  s.t.  Ax + s = b, s in K``. With K environment contacts
the variables are

    x = [eta, (a_1, b_1, f_1, tau_1), (a_2, b_2, f_2, tau_2), (a_k, b_k, g_k) for k < K]

(``9 + 3K`` columns), ``q = -e_eta`` (maximise eta), ``P = 0``, and the rows of ``A`` are

    rows 0..2            zero cone    sum of forces               = -(M g + F_ext)
    rows 3..5            zero cone    sum of moments - eta l      = -(com x M g + tau_ext)
    rows 6, 7            nonnegative  f_i <= f_max
    4 rows per finger    SOC(4)       (mu f_i, a_i, b_i, tau_i / e_r)
    3 rows per env       SOC(3)       (mu_env g_k, a_k, b_k)

(``16 + 3K`` rows). ``f_i >= 0`` and ``g_k >= 0`` have no rows of their own: the cones imply them
(``mu f_i >= ||(a_i, b_i, tau_i / e_r)|| >= 0`` with ``mu > 0``, and ``mu_env > 0`` likewise, both
validated by :class:`~screwmetric.socp.problem.MetricParams`), and without the redundant rows
Clarabel takes one iteration fewer on most programs (docs/socp.md).

The sparsity pattern depends on K only, so it is built once per K (:class:`ConicLayout`) and
each instance only fills the ``nnz`` values, vectorised over a batch (:mod:`screwmetric.socp.fast`
solves them).
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.vectors import cross
from screwmetric.socp.problem import MetricParams, tangent_basis

Array = NDArray[np.float64]


class ConicLayout:
    """Sparsity pattern, cones and index maps of the conic program for K environment contacts.

    Attributes:
        n_env: K.
        n_cols: Number of variables, ``9 + 3K``.
        n_rows: Number of constraint rows, ``16 + 3K``.
        n_nonneg: Rows of the nonnegative cone (``f_i <= f_max``), 2.
        indices: CSC row indices, shape (nnz,).
        indptr: CSC column pointers, shape (n_cols + 1,).
        cones: Clarabel cone list matching the row blocks.
    """

    def __init__(self, n_env: int) -> None:
        self.n_env = n_env
        self.n_cols = 9 + 3 * n_env
        self.n_rows = 16 + 3 * n_env
        self.n_nonneg = 2
        self.row_f_upper = (6, 7)
        soc_finger = [8 + 4 * i for i in range(2)]
        soc_env = [16 + 3 * k for k in range(n_env)]
        eq = [0, 1, 2, 3, 4, 5]

        # Each column: its rows, and for each row the slot of the "source" vector (see values())
        # that holds the entry. Source layout per instance:
        #   0..2 -l | 3..20 finger frames [t1, t2, n] (2x3x3) | 21..38 c_i x frame (2x3x3)
        #   39 -1 | 40 +1 | 41 -mu | 42 -1/e_r | 43 -mu_env
        #   44 + 9k .. env frames [s1, s2, v] (Kx3x3) | 44 + 9K + 9k .. e_k x frame (Kx3x3)
        def vec(base: int) -> list[int]:
            return [base, base + 1, base + 2]

        columns: list[list[int]] = [[3, 4, 5]]  # eta
        sources: list[list[int]] = [vec(0)]
        for i in range(2):
            s = soc_finger[i]
            frame = [3 + 9 * i + 3 * j for j in range(3)]
            moment = [21 + 9 * i + 3 * j for j in range(3)]
            columns += [[*eq, s + 1], [*eq, s + 2], [*eq, 6 + i, s], [3, 4, 5, s + 3]]
            sources += [
                vec(frame[0]) + vec(moment[0]) + [39],
                vec(frame[1]) + vec(moment[1]) + [39],
                vec(frame[2]) + vec(moment[2]) + [40, 41],
                [*vec(frame[2]), 42],
            ]
        for k in range(n_env):
            s = soc_env[k]
            frame = [44 + 9 * k + 3 * j for j in range(3)]
            moment = [44 + 9 * n_env + 9 * k + 3 * j for j in range(3)]
            columns += [[*eq, s + 1], [*eq, s + 2], [*eq, s]]
            sources += [
                vec(frame[0]) + vec(moment[0]) + [39],
                vec(frame[1]) + vec(moment[1]) + [39],
                vec(frame[2]) + vec(moment[2]) + [43],
            ]
        self.gather = np.concatenate([np.asarray(c, dtype=np.int64) for c in sources])
        self.indices = np.concatenate([np.asarray(c, dtype=np.int64) for c in columns])
        self.indptr = np.concatenate([[0], np.cumsum([len(c) for c in columns])]).astype(np.int64)
        self.cones = [
            clarabel.ZeroConeT(6),
            clarabel.NonnegativeConeT(self.n_nonneg),
            *[clarabel.SecondOrderConeT(4) for _ in range(2)],
            *[clarabel.SecondOrderConeT(3) for _ in range(n_env)],
        ]
        # Positions in the A entries of the force rows (0..2) of each finger's a, b, f columns and
        # each env contact's a, b, g columns: the friction frames [t1, t2, n] / [s1, s2, v].
        starts = self.indptr[:-1]
        finger_cols = np.arange(1, 9).reshape(2, 4)[:, :3]
        env_cols = 9 + np.arange(3 * n_env).reshape(n_env, 3)
        self.finger_frame_slots = starts[finger_cols][..., None] + np.arange(3)  # (2, 3, 3)
        self.env_frame_slots = starts[env_cols][..., None] + np.arange(3)  # (K, 3, 3)
        self.q = np.zeros(self.n_cols)
        self.q[0] = -1.0
        self.P = sp.csc_matrix((self.n_cols, self.n_cols))

    @property
    def nnz(self) -> int:
        """Number of stored entries of A."""
        return int(self.indices.shape[0])

    def values(
        self,
        contacts: Array,
        normals: Array,
        tangents: tuple[Array, Array],
        direction: Array,
        environment: Environment,
        mu: Array,
        mu_env: float,
        e_r: float,
    ) -> Array:
        """The entries of A for a batch, in CSC order.

        Args:
            contacts: Shape (N, 2, 3).
            normals: Inward unit normals, shape (N, 2, 3).
            tangents: ``tangent_basis(normals)``, two arrays of shape (N, 2, 3).
            direction: Task directions, shape (N, 3).
            environment: The K environment contacts shared by the batch.
            mu: Finger friction per instance, shape (N,).
            mu_env: Environment friction.
            e_r: Torsion radius, metres.

        Returns:
            Shape (N, nnz).
        """
        n = contacts.shape[0]
        t1, t2 = tangents
        frames = np.stack([t1, t2, normals], axis=2)  # (N, 2, 3, 3)
        moments = cross(contacts[:, :, None, :], frames)
        consts = np.empty((n, 5))
        consts[:, 0] = -1.0
        consts[:, 1] = 1.0
        consts[:, 2] = -mu
        consts[:, 3] = -1.0 / e_r
        consts[:, 4] = -mu_env
        parts = [-direction, frames.reshape(n, 18), moments.reshape(n, 18), consts]
        if self.n_env:
            parts.append(np.broadcast_to(environment.source, (n, environment.source.shape[0])))
        source = np.concatenate(parts, axis=1)
        return np.ascontiguousarray(source[:, self.gather])

    def values_single(
        self,
        contacts: Array,
        normals: Array,
        direction: Array,
        environment: Environment,
        mu: float,
        mu_env: float,
        e_r: float,
    ) -> Array:
        """:meth:`values` for one instance, in plain Python arithmetic.

        For a single instance numpy's per-call overhead costs more than the SOCP solve, so the
        same source vector is built from Python floats (same tangent construction as
        :func:`~screwmetric.socp.problem.tangent_basis`). A test checks it against :meth:`values`.

        Args:
            contacts: Shape (2, 3), metres.
            normals: Inward unit normals, shape (2, 3).
            direction: Task direction, shape (3,).
            environment: The K environment contacts.
            mu: Finger friction.
            mu_env: Environment friction.
            e_r: Torsion radius, metres.

        Returns:
            Shape (nnz,).
        """
        source: list[float] = [-float(v) for v in direction]
        frames: list[list[tuple[float, float, float]]] = []
        for nx, ny, nz in normals.tolist():
            sign = 1.0 if nz >= 0.0 else -1.0
            a = -1.0 / (sign + nz)
            b = nx * ny * a
            frames.append(
                [(1.0 + sign * nx * nx * a, sign * b, -sign * nx), (b, sign + ny * ny * a, -ny), (nx, ny, nz)]
            )
        for frame in frames:
            for vec in frame:
                source.extend(vec)
        for (cx, cy, cz), frame in zip(contacts.tolist(), frames, strict=True):
            for vx, vy, vz in frame:
                source.extend((cy * vz - cz * vy, cz * vx - cx * vz, cx * vy - cy * vx))
        source.extend((-1.0, 1.0, -float(mu), -1.0 / e_r, -mu_env))
        if self.n_env:
            source.extend(environment.source.tolist())
        out: Array = np.asarray(source, dtype=np.float64)[self.gather]
        return out

    def rhs(self, params: MetricParams) -> Array:
        """The vector b, shape (n_rows,)."""
        b = np.zeros(self.n_rows)
        b[0:3] = -params.load_force
        b[3:6] = -params.load_moment
        b[list(self.row_f_upper)] = params.f_max
        return b

    def matrix(self, values: Array) -> sp.csc_matrix:
        """A as a CSC matrix from one row of :meth:`values`."""
        return sp.csc_matrix((values, self.indices, self.indptr), shape=(self.n_rows, self.n_cols))


class Environment(NamedTuple):
    """Environment point contacts with their friction frames, precomputed once per batch.

    Attributes:
        points: ``e_k``, shape (K, 3), metres.
        normals: Inward unit normals ``v_k``, shape (K, 3).
        s1, s2: Tangents with ``s1 x s2 = v``, shape (K, 3) each.
        source: The environment's slots of the A entries, ``[s1, s2, v]`` then ``e x [s1, s2, v]``,
            shape (18K,).
    """

    points: Array
    normals: Array
    s1: Array
    s2: Array
    source: Array


@lru_cache(maxsize=256)
def _environment_cached(points_bytes: bytes, normals_bytes: bytes) -> Environment:
    points = np.frombuffer(points_bytes, dtype=np.float64).reshape(-1, 3)
    normals = np.frombuffer(normals_bytes, dtype=np.float64).reshape(-1, 3)
    s1, s2 = tangent_basis(normals)
    frames = np.stack([s1, s2, normals], axis=1)  # (K, 3, 3)
    source = np.concatenate([frames.reshape(-1), cross(points[:, None, :], frames).reshape(-1)])
    source.setflags(write=False)
    return Environment(points, normals, s1, s2, source)


def make_environment(points: ArrayLike | None, normals: ArrayLike | None) -> Environment:
    """Validate environment contacts and precompute their part of A (cached by value).

    Args:
        points: ``e_k``, shape (K, 3), metres, or ``None`` for none.
        normals: Inward unit normals ``v_k``, shape (K, 3), or ``None``.

    Raises:
        InvalidInputError: shapes differ or a value is not finite.
    """
    env_p = np.zeros((0, 3)) if points is None else np.asarray(points, dtype=np.float64).reshape(-1, 3)
    env_n = np.zeros((0, 3)) if normals is None else np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if env_p.shape != env_n.shape:
        raise InvalidInputError("env points and normals must have the same shape (K, 3)", field="env")
    if not (np.all(np.isfinite(env_p)) and np.all(np.isfinite(env_n))):
        raise InvalidInputError("env points and normals must be finite", field="env")
    return _environment_cached(np.ascontiguousarray(env_p).tobytes(), np.ascontiguousarray(env_n).tobytes())


@lru_cache(maxsize=8)
def conic_layout(n_env: int) -> ConicLayout:
    """The cached :class:`ConicLayout` for K = ``n_env`` environment contacts."""
    return ConicLayout(n_env)
