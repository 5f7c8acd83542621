"""The network's input: a contact pair and the task screw as 12 numbers in {O}.

``x = [c_1, c_2, l, m]`` (DESIGN.md section 2, step 4): the two contacts (metres), the unit screw
direction and its moment ``m = p x l`` (metres), all in the object frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.geometry.screw import Screw

#: Names of the 12 input columns, in order (also the Parquet column names of the datasets).
FEATURE_NAMES = (
    "c1_x",
    "c1_y",
    "c1_z",
    "c2_x",
    "c2_y",
    "c2_z",
    "l_x",
    "l_y",
    "l_z",
    "m_x",
    "m_y",
    "m_z",
)


def pair_features(contacts: ArrayLike, screw: Screw) -> NDArray[np.float32]:
    """Network inputs for N contact pairs and one screw.

    Args:
        contacts: Pairs ``(c_1, c_2)`` in {O}, shape (N, 2, 3), metres.
        screw: The task screw in {O}.

    Returns:
        Shape (N, 12), float32: ``[c_1, c_2, l, m]`` per row.
    """
    c = np.asarray(contacts, dtype=np.float64).reshape(-1, 6)
    sv = np.broadcast_to(screw.as_vector(), (c.shape[0], 6))
    return np.ascontiguousarray(np.hstack([c, sv]), dtype=np.float32)
