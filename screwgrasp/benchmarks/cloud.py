"""``screwgrasp bench cloud``: how well the robust box sees through sensor noise, strays and clutter.

Every number is measured against a known truth:

* **noise**: a 16 x 7 x 21 cm box (:func:`~screwmetric.geometry.synthetic.sensor_scene`, 20,000
  points on its seen faces) at sigma = 0.5, 1 and 2 mm, several seeds: the extent error of the
  robust fit (``cloud_filter="robust"``) and of min/max (``"none"``), and whether it plans;
* **points**: sigma = 1 mm at 2,000, 20,000 and 200,000 points (min/max grows with the count, the
  fit should not);
* **outliers**: sigma = 1 mm with 2 % and 5 % strays within 3 cm of the box;
* **scene**: the box with a 30 x 30 cm patch of table around it and a second box 10 cm away,
  ``segment="auto"`` with a hint at the box (and without), against the true centre;
* **real**: the two real clouds of ``shared/data/real_clouds`` (raw fit, robust fit, true size).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from screwmetric.errors import ScrewGraspError
from screwmetric.geometry.cloud_io import load_cloud
from screwmetric.geometry.conditioning import condition_cloud
from screwmetric.geometry.obb import fit_box
from screwmetric.geometry.synthetic import SensorScene, sensor_scene
from service.planner.pipeline import network_scorer, plan
from service.planner.types import PlanOptions

#: The box of the issue: 16 x 7 x 21 cm (long, narrow, height).
EXTENTS = (0.16, 0.07, 0.21)
#: True sizes (narrow, long, height) of the real clouds' boxes, metres (shared/data/real_clouds/README.md).
REAL_TRUTH = {"cheezit_cracker_box": (0.060, 0.158, 0.210), "domino_sugar_box": (0.038, 0.089, 0.175)}


@dataclass(frozen=True)
class ExtentRow:
    """Extent errors (fitted - true, millimetres, per axis long/narrow/height) over seeds.

    Attributes:
        case: What was measured.
        robust_mean_mm: Mean error of the robust fit.
        robust_max_abs_mm: Largest absolute error of the robust fit.
        raw_mean_mm: Mean error of min/max.
        planned: Seeds whose plan succeeded with the defaults, of ``seeds``.
        seeds: Seeds measured.
        noise_mm: Median noise the fit estimated, millimetres.
    """

    case: str
    robust_mean_mm: list[float]
    robust_max_abs_mm: list[float]
    raw_mean_mm: list[float]
    planned: int
    seeds: int
    noise_mm: float | None


@dataclass(frozen=True)
class SceneRow:
    """A scene crop planned with ``segment="auto"``.

    Attributes:
        case: ``hint`` or ``largest``.
        centre_error_mm: Distance of the box centre from the true one, per seed, millimetres.
        extent_error_mm: Largest absolute extent error per seed, millimetres.
        plane_removed: Points removed as the support plane, per seed.
        clusters: Clusters found, per seed.
        none_error: What ``segment="none"`` answers on the same crop (first seed).
    """

    case: str
    centre_error_mm: list[float]
    extent_error_mm: list[float]
    plane_removed: list[int]
    clusters: list[int]
    none_error: str | None


@dataclass(frozen=True)
class RealRow:
    """A real cloud: raw and robust extents beside the true ones (narrow, long, height, mm)."""

    cloud: str
    points: int
    raw_mm: list[float]
    robust_mm: list[float]
    true_mm: list[float]
    closer: list[bool]
    noise_mm: float | None


@dataclass(frozen=True)
class CloudBenchmark:
    """Everything :mod:`screwgrasp.benchmarks.cloud` measures."""

    extents: list[ExtentRow] = field(default_factory=list)
    scenes: list[SceneRow] = field(default_factory=list)
    real: list[RealRow] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return asdict(self)


def _mm(values: Any) -> list[float]:
    return [round(float(v) * 1e3, 3) for v in np.asarray(values).ravel()]


def _extent_row(case: str, scenes: list[SensorScene]) -> ExtentRow:
    up = np.array([0.0, 0.0, 1.0])
    robust, raw, noises, planned = [], [], [], 0
    scorer = network_scorer()
    for scene in scenes:
        truth = scene.truth
        result = None
        try:
            result = plan(scene.points, truth.screw, PlanOptions(env_contacts=truth.env), scorer=scorer)
            planned += 1
        except ScrewGraspError:
            pass
        conditioned = condition_cloud(scene.points, up)
        fit = fit_box(conditioned.points, "gravity", up, "edge_fit", conditioned.spacing)
        box = result.bounding_box if result is not None else fit.box
        robust.append(box.extents - truth.extents)
        raw.append(fit_box(scene.points, "gravity", up, "min_max").box.extents - truth.extents)
        if fit.noise is not None:
            noises.append(fit.noise)
    r = np.array(robust)
    return ExtentRow(
        case=case,
        robust_mean_mm=_mm(r.mean(axis=0)),
        robust_max_abs_mm=_mm(np.abs(r).max(axis=0)),
        raw_mean_mm=_mm(np.mean(raw, axis=0)),
        planned=planned,
        seeds=len(scenes),
        noise_mm=round(float(np.median(noises)) * 1e3, 3) if noises else None,
    )


def _scene_row(case: str, seeds: int) -> SceneRow:
    scorer = network_scorer()
    centre, extent, plane, clusters = [], [], [], []
    none_error = None
    for seed in range(seeds):
        scene = sensor_scene(EXTENTS, n=20000, noise=0.001, outliers=0.02, table=0.3, neighbour=0.1, seed=seed)
        truth = scene.truth
        c = truth.center
        hint = (float(c[0]), float(c[1]), float(c[2])) if case == "hint" else None
        options = PlanOptions(env_contacts=truth.env, segment="auto", object_hint=hint)
        result = plan(scene.points, truth.screw, options, scorer=scorer)
        centre.append(float(np.linalg.norm(result.bounding_box.center - truth.center)))
        extent.append(float(np.abs(result.bounding_box.extents - truth.extents).max()))
        plane.append(result.cloud.support)
        clusters.append(result.cloud.clusters)
        if seed == 0:
            try:
                plan(scene.points, truth.screw, PlanOptions(env_contacts=truth.env), scorer=scorer)
            except ScrewGraspError as exc:
                none_error = exc.code
    return SceneRow(case, _mm(centre), _mm(extent), plane, clusters, none_error)


def _real_row(path: Path) -> RealRow:
    points = load_cloud(path).points
    up = np.array([0.0, 0.0, 1.0])
    raw = fit_box(points, "gravity", up, "min_max").box.extents
    conditioned = condition_cloud(points, up)
    fit = fit_box(conditioned.points, "gravity", up, "edge_fit", conditioned.spacing)
    order = [1, 0, 2]  # narrow, long, height
    true = np.array(REAL_TRUTH[path.stem])
    raw_e, rob_e = raw[order], fit.box.extents[order]
    return RealRow(
        cloud=path.stem,
        points=int(points.shape[0]),
        raw_mm=_mm(raw_e),
        robust_mm=_mm(rob_e),
        true_mm=_mm(true),
        closer=[bool(v) for v in np.abs(rob_e - true) < np.abs(raw_e - true)],
        noise_mm=None if fit.noise is None else round(fit.noise * 1e3, 3),
    )


def run_cloud_benchmark(
    seeds: int = 5, real_clouds: Path | None = None, progress: Callable[[int], None] | None = None
) -> CloudBenchmark:
    """Measure every case of the module docstring.

    Args:
        seeds: Seeds per synthetic case.
        real_clouds: Folder of the real clouds (skipped when ``None`` or missing).
        progress: Called with 1 after each case.
    """
    step = progress or (lambda _: None)
    rows = []
    for sigma in (0.0005, 0.001, 0.002):
        scenes = [sensor_scene(EXTENTS, n=20000, noise=sigma, seed=s) for s in range(seeds)]
        rows.append(_extent_row(f"sigma {sigma * 1e3:g} mm, 20000 points", scenes))
        step(1)
    for n in (2000, 200000):
        scenes = [sensor_scene(EXTENTS, n=n, noise=0.001, seed=s) for s in range(seeds)]
        rows.append(_extent_row(f"sigma 1 mm, {n} points", scenes))
        step(1)
    for fraction in (0.02, 0.05):
        scenes = [sensor_scene(EXTENTS, n=20000, noise=0.001, outliers=fraction, seed=s) for s in range(seeds)]
        rows.append(_extent_row(f"sigma 1 mm, {fraction:.0%} strays within 3 cm", scenes))
        step(1)
    scenes_rows = [_scene_row(case, seeds) for case in ("hint", "largest")]
    step(1)
    real = []
    if real_clouds is not None and real_clouds.is_dir():
        real = [_real_row(real_clouds / f"{name}.ply") for name in REAL_TRUTH if (real_clouds / f"{name}.ply").exists()]
    step(1)
    return CloudBenchmark(rows, scenes_rows, real)
