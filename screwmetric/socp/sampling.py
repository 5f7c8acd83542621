"""Random grasp instances on household-size boxes, for tests and benchmarks of the metric.

Each instance is a box in its object frame {O} (centre at the origin, z up, contact faces
normal to y), an antipodal contact pair at a uniform point of the contact face and its mirror,
and a task screw from one of three families:

* ``pivot``: along a bottom edge parallel to y, the edge's two ends as environment contacts
  with normal +z (the table) -- the paper's family;
* ``horizontal``: a random horizontal direction, no environment contacts;
* ``random``: a uniform direction on the sphere, no environment contacts.

About a third of the non-pivot instances are infeasible (DESIGN.md section 4), so a sample
exercises both outcomes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from screwmetric.errors import InvalidInputError
from screwmetric.socp.problem import GraspInstance, make_instance

#: Box sizes (x, y, z) drawn uniformly within these bounds, metres: y fits the Panda's 0.08 m.
BOX_LOW = (0.05, 0.03, 0.06)
BOX_HIGH = (0.25, 0.075, 0.30)
FAMILIES = ("pivot", "horizontal", "random")


class SampledInstance(NamedTuple):
    """An instance and where it came from.

    Attributes:
        instance: The grasp instance in {O}.
        extents: Box side lengths (x, y, z), metres, shape (3,).
        family: Screw family name.
    """

    instance: GraspInstance
    extents: np.ndarray
    family: str


def random_instance(rng: np.random.Generator, family: str | None = None) -> SampledInstance:
    """Draw one instance.

    Args:
        rng: Random generator (seed it for reproducible samples).
        family: One of :data:`FAMILIES`, or ``None`` to draw one uniformly.

    Returns:
        The sampled instance.
    """
    fam = family or str(rng.choice(FAMILIES))
    ext = rng.uniform(BOX_LOW, BOX_HIGH)
    half = 0.5 * ext
    x, z = rng.uniform(-half[[0, 2]], half[[0, 2]])
    c1, c2 = [x, -half[1], z], [x, half[1], z]
    n1, n2 = [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]
    if fam == "pivot":
        side = rng.choice([-1.0, 1.0])
        edge_x = side * half[0]
        env_points = np.array([[edge_x, -half[1], -half[2]], [edge_x, half[1], -half[2]]])
        env_normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
        direction = np.array([0.0, side, 0.0])  # tipping over the edge lifts the far side
        inst = make_instance(c1, n1, c2, n2, direction, env_points, env_normals)
    elif fam == "horizontal":
        angle = rng.uniform(0.0, 2.0 * np.pi)
        inst = make_instance(c1, n1, c2, n2, [np.cos(angle), np.sin(angle), 0.0])
    elif fam == "random":
        d = rng.normal(size=3)
        inst = make_instance(c1, n1, c2, n2, d / np.linalg.norm(d))
    else:
        raise InvalidInputError(f"unknown screw family {fam!r}; use one of {FAMILIES}", field="family")
    return SampledInstance(inst, ext, fam)


def random_instances(n: int, seed: int = 0) -> list[SampledInstance]:
    """Draw ``n`` instances with families in turn (pivot, horizontal, random, pivot, ...)."""
    rng = np.random.default_rng(seed)
    return [random_instance(rng, FAMILIES[i % len(FAMILIES)]) for i in range(n)]
