"""The object catalogue: household-sized boxes and cylinders and scaled pybullet_data models.

Every object is described in its canonical resting frame: ``z`` up, resting on its bottom face,
``x``/``y`` along the bounding box edges. ``ObjectSpec.extents`` is that axis-aligned bounding box
(full edge lengths, metres). Every entry is graspable by the Panda hand (at least one horizontal
edge at most :data:`MAX_GRASP_WIDTH`: the hand's :data:`~sim_harness.panda.MAX_OPENING` less its
:data:`~sim_harness.panda.OPENING_CLEARANCE`) and stands stably on the table in that frame
(tests/sim_harness/test_scene.py checks both).

Masses are kilograms. ``lateral_friction`` is the object's own coefficient; PyBullet multiplies the
coefficients of the two bodies in contact, and the harness gives the finger pads 1.0, so the
finger-object coefficient equals ``lateral_friction``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from sim_harness.errors import UnknownObjectError
from sim_harness.panda import MAX_OPENING, OPENING_CLEARANCE

ObjectKind = Literal["box", "cylinder", "urdf"]

#: Widest horizontal edge (metres) an object may have on its narrow side to count as graspable.
MAX_GRASP_WIDTH = MAX_OPENING - OPENING_CLEARANCE


@dataclass(frozen=True)
class ObjectSpec:
    """One catalogue object.

    Attributes:
        name: Unique name (snake_case).
        kind: ``"box"`` and ``"cylinder"`` are built from primitive shapes; ``"urdf"`` is loaded.
        size: Box: full extents ``(x, y, z)``; cylinder: ``(radius, height)``; URDF: the bounding
            box extents ``(x, y, z)`` of the scaled model in its resting frame. Metres.
        mass: Kilograms.
        lateral_friction: Coulomb coefficient of the object's surface (see the module docstring).
        urdf: Path relative to ``pybullet_data`` (URDF objects only), else ``None``.
        scale: ``globalScaling`` applied when loading a URDF (1.0 for primitives).
        spinning_friction: Torsional friction coefficient (metres), small.
        rolling_friction: Rolling friction coefficient (metres), small.
        rgba: Colour of the visual shape of primitives, 4 floats in [0, 1].
        base_rpy: Roll, pitch, yaw (radians) of the model in its resting frame: URDF meshes that
            are modelled with another axis up, or that rest on a slanted face, are turned by this
            so that they lie as they settle on a flat table. Zero for primitives.
        source: Where the shape comes from (e.g. ``"YCB-like"``, ``"pybullet_data"``).
    """

    name: str
    kind: ObjectKind
    size: tuple[float, ...]
    mass: float
    lateral_friction: float
    urdf: str | None = None
    scale: float = 1.0
    spinning_friction: float = 0.001
    rolling_friction: float = 0.0001
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    base_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = "YCB-like"

    @property
    def extents(self) -> tuple[float, float, float]:
        """Full edge lengths ``(x, y, z)`` of the axis-aligned bounding box in the resting frame, metres."""
        if self.kind == "cylinder":
            radius, height = self.size
            return (2.0 * radius, 2.0 * radius, height)
        x, y, z = self.size
        return (x, y, z)

    @property
    def grasp_width(self) -> float:
        """The narrower horizontal bounding-box edge, metres (what the fingers close across)."""
        x, y, _ = self.extents
        return min(x, y)


def _box(
    name: str, x: float, y: float, z: float, mass: float, mu: float, rgba: tuple[float, float, float, float]
) -> ObjectSpec:
    return ObjectSpec(name, "box", (x, y, z), mass, mu, rgba=rgba)


def _cyl(
    name: str, radius: float, height: float, mass: float, mu: float, rgba: tuple[float, float, float, float]
) -> ObjectSpec:
    return ObjectSpec(name, "cylinder", (radius, height), mass, mu, rgba=rgba)


def _urdf(
    name: str,
    path: str,
    scale: float,
    extents: tuple[float, float, float],
    mass: float,
    mu: float,
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> ObjectSpec:
    return ObjectSpec(name, "urdf", extents, mass, mu, urdf=path, scale=scale, base_rpy=rpy, source="pybullet_data")


_RED = (0.8, 0.15, 0.1, 1.0)
_YELLOW = (0.95, 0.8, 0.1, 1.0)
_BLUE = (0.15, 0.3, 0.8, 1.0)
_GREEN = (0.2, 0.65, 0.25, 1.0)
_WHITE = (0.92, 0.92, 0.9, 1.0)
_BROWN = (0.55, 0.35, 0.18, 1.0)
_METAL = (0.7, 0.72, 0.75, 1.0)
_ORANGE = (0.95, 0.5, 0.1, 1.0)
_BLACK = (0.1, 0.1, 0.1, 1.0)
_PINK = (0.9, 0.5, 0.7, 1.0)

#: The catalogue, in a fixed order (boxes, cylinders, pybullet_data models).
CATALOGUE: tuple[ObjectSpec, ...] = (
    # Boxes (cardboard mu 0.5, plastic 0.4-0.45, wood 0.6, foam/rubber 0.8).
    _box("cracker_box", 0.16, 0.06, 0.21, 0.411, 0.5, _RED),
    _box("sugar_box", 0.09, 0.045, 0.175, 0.514, 0.5, _YELLOW),
    _box("pudding_box", 0.089, 0.035, 0.11, 0.187, 0.5, _BROWN),
    _box("gelatin_box", 0.089, 0.028, 0.073, 0.097, 0.5, _RED),
    _box("potted_meat_can", 0.10, 0.055, 0.083, 0.370, 0.4, _BLUE),
    _box("mustard_bottle", 0.095, 0.055, 0.19, 0.603, 0.45, _YELLOW),
    _box("bleach_cleanser", 0.098, 0.065, 0.25, 1.131, 0.45, _WHITE),
    _box("soap_bar", 0.09, 0.055, 0.032, 0.130, 0.35, _PINK),
    _box("tea_box", 0.135, 0.065, 0.075, 0.120, 0.5, _GREEN),
    _box("juice_box", 0.063, 0.04, 0.105, 0.220, 0.5, _ORANGE),
    _box("milk_carton_small", 0.065, 0.065, 0.145, 0.530, 0.5, _WHITE),
    _box("cereal_box_small", 0.13, 0.05, 0.19, 0.100, 0.5, _YELLOW),
    _box("toothpaste_box", 0.19, 0.045, 0.04, 0.140, 0.5, _WHITE),
    _box("foam_brick", 0.075, 0.05, 0.05, 0.028, 0.8, _RED),
    _box("rubiks_cube", 0.057, 0.057, 0.057, 0.094, 0.45, _BLUE),
    _box("remote_control", 0.18, 0.048, 0.022, 0.120, 0.45, _BLACK),
    _box("sponge", 0.10, 0.065, 0.03, 0.015, 0.8, _YELLOW),
    _box("butter_stick", 0.12, 0.032, 0.032, 0.113, 0.4, _YELLOW),
    _box("cheese_block", 0.10, 0.06, 0.04, 0.200, 0.45, _ORANGE),
    _box("spatula_handle", 0.20, 0.025, 0.02, 0.050, 0.5, _BLACK),
    _box("wooden_block", 0.07, 0.045, 0.12, 0.180, 0.6, _BROWN),
    _box("chocolate_bar", 0.155, 0.065, 0.02, 0.100, 0.45, _BROWN),
    # Cylinders (tin 0.4, plastic 0.45, paper 0.5, glass 0.35, wax 0.5).
    _cyl("chips_can", 0.035, 0.25, 0.205, 0.45, _RED),
    _cyl("tomato_soup_can", 0.0335, 0.101, 0.349, 0.4, _RED),
    _cyl("tuna_can", 0.033, 0.035, 0.110, 0.4, _METAL),
    _cyl("coffee_can_small", 0.0345, 0.10, 0.250, 0.4, _BROWN),
    _cyl("soda_can", 0.033, 0.122, 0.370, 0.4, _RED),
    _cyl("energy_drink_can", 0.0265, 0.168, 0.270, 0.4, _BLUE),
    _cyl("cup_small", 0.0275, 0.06, 0.030, 0.5, _GREEN),
    _cyl("cup_medium", 0.030, 0.062, 0.035, 0.5, _YELLOW),
    _cyl("cup_large", 0.0325, 0.065, 0.040, 0.5, _BLUE),
    _cyl("water_bottle_small", 0.033, 0.20, 0.520, 0.45, _BLUE),
    _cyl("spray_can", 0.026, 0.15, 0.200, 0.4, _METAL),
    _cyl("pill_bottle", 0.02, 0.07, 0.050, 0.45, _ORANGE),
    _cyl("glue_stick", 0.014, 0.09, 0.040, 0.45, _PINK),
    _cyl("battery_d", 0.017, 0.061, 0.140, 0.4, _BLACK),
    _cyl("candle", 0.03, 0.08, 0.200, 0.5, _WHITE),
    _cyl("salt_shaker", 0.025, 0.09, 0.100, 0.35, _WHITE),
    _cyl("large_marker", 0.0095, 0.12, 0.016, 0.45, _BLACK),
    _cyl("screwdriver_handle", 0.016, 0.10, 0.060, 0.5, _ORANGE),
    _cyl("jam_jar", 0.034, 0.085, 0.350, 0.35, _PINK),
    # pybullet_data models, scaled to graspable sizes (extents measured after scaling).
    _urdf("cube_small", "cube_small.urdf", 1.0, (0.05, 0.05, 0.05), 0.100, 0.6),
    _urdf("block", "block.urdf", 1.0, (0.10, 0.018, 0.018), 0.030, 0.6),
    _urdf("domino", "domino/domino.urdf", 2.0, (0.0127, 0.0508, 0.1016), 0.060, 0.5),
    _urdf("jenga_block", "jenga/jenga.urdf", 1.0, (0.15, 0.05, 0.03), 0.050, 0.6),
    _urdf("lego_brick", "lego/lego.urdf", 1.5, (0.050, 0.050, 0.0365), 0.030, 0.45),
    _urdf("rubber_duck", "duck_vhacd.urdf", 0.7, (0.0659, 0.0486, 0.0621), 0.060, 0.8, (1.5708, 0.0, 0.0)),
    _urdf("teddy_bear", "teddy_vhacd.urdf", 0.7, (0.0636, 0.0810, 0.0658), 0.050, 0.9, (-0.170, -0.037, 0.0)),
    _urdf("mug", "objects/mug.urdf", 0.6, (0.0552, 0.0790, 0.0660), 0.300, 0.4),
    _urdf(
        "random_shape_009", "random_urdfs/009/009.urdf", 0.6, (0.0254, 0.0617, 0.0260), 0.040, 0.5, (0.018, 0.0, 0.0)
    ),
    _urdf(
        "random_shape_016",
        "random_urdfs/016/016.urdf",
        0.6,
        (0.0627, 0.0618, 0.0334),
        0.050,
        0.5,
        (0.0955, -0.0706, 0.0),
    ),
    _urdf(
        "random_shape_033",
        "random_urdfs/033/033.urdf",
        0.6,
        (0.0249, 0.0613, 0.0263),
        0.040,
        0.5,
        (0.0235, 0.0271, 0.0),
    ),
    _urdf(
        "random_shape_038",
        "random_urdfs/038/038.urdf",
        0.6,
        (0.0615, 0.0625, 0.0268),
        0.050,
        0.5,
        (0.0268, 0.0067, 0.0),
    ),
)

_BY_NAME = {spec.name: spec for spec in CATALOGUE}


def get_object(name: str) -> ObjectSpec:
    """The catalogue entry called ``name``.

    Raises:
        UnknownObjectError: no such object; the message lists the valid names.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise UnknownObjectError(
            f"unknown object {name!r}; choose one of: {', '.join(sorted(_BY_NAME))}", field="object"
        ) from None


def object_names() -> tuple[str, ...]:
    """Names of all catalogue objects, in catalogue order."""
    return tuple(spec.name for spec in CATALOGUE)
