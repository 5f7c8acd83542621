"""Whether two checkouts plan (and re-score) the same, bit for bit, on a fixed set of noisy scenes.

12 scenes (three box sizes, 0.5-2 mm noise, 0-5 % strays within 3 cm and, for the last seed, 10 %
reaching a metre out; 3,000 and 20,000 points, four seeds and view angles), each planned with both
heuristics and re-ranks 0 and 8; every pose matrix, width and contact, the region, every point's
score, the box and the cloud report are kept. The first four scenes also re-score 150 candidate
grasps (``bench/score_cost.py``'s, keys ``score_*``) with the Panda and the Robotiq 2F-140: every
candidate's rank, reason, detail, opening, width, contacts, normals and eta.

    PYTHONPATH=/tmp/base .venv/bin/python bench/plan_identity.py dump /tmp/base.npz   # the other tree
    .venv/bin/python bench/plan_identity.py dump /tmp/here.npz
    .venv/bin/python bench/plan_identity.py compare /tmp/base.npz /tmp/here.npz     # exit 1 on a difference

``compare --atol X`` lets numbers differ by ``X`` (a change that sums in another order moves the
last bits of a contact, and the SOCP's eta by far less than its 1e-8 tolerance); names and
counts must still match exactly.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

SCENES = [((0.16, 0.06, 0.21), 0.001, 0.02), ((0.05, 0.05, 0.12), 0.0005, 0.0), ((0.2, 0.07, 0.1), 0.002, 0.05)]
#: How far the strays reach from the box, metres, per seed: the last seed's reach a metre out, as a
#: depth camera's flying pixels against a far background do (the outlier filter's grid of millions
#: of voxels, screwmetric/geometry/voxels.py).
STRAY_REACH = (0.03, 0.03, 0.03, 1.0)


def dump(path: str) -> None:
    """Plan every case and save the results to ``path`` (.npz)."""
    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.pipeline import plan
    from service.planner.types import PlanOptions

    out: dict[str, np.ndarray] = {}
    cases = [(extents, noise, strays, seed) for seed in range(4) for extents, noise, strays in SCENES]
    for index, (extents, noise, strays, seed) in enumerate(cases):
        n = 20000 if seed % 2 == 0 else 3000
        scene = sensor_scene(
            extents=extents,
            n=n,
            noise=noise,
            outliers=max(strays, 0.1 * (STRAY_REACH[seed] > 0.5)),
            outlier_range=STRAY_REACH[seed],
            seed=seed,
            angle=0.3 * seed,
        )
        for heuristic in ("cells", "random"):
            for rerank in (0, 8):
                key = f"{index}_{heuristic}_{rerank}"
                options = PlanOptions(env_contacts=scene.truth.env, heuristic=heuristic, rerank=rerank)
                try:
                    result = plan(scene.points, scene.truth.screw, options)
                except Exception as exc:  # a refusal is a result too
                    out[f"{key}_error"] = np.array(type(exc).__name__)
                    continue
                out[f"{key}_poses"] = np.array([p.matrix for p in result.poses]).reshape(-1, 4, 4)
                out[f"{key}_widths"] = np.array([p.width for p in result.poses])
                out[f"{key}_contacts"] = np.array([p.contacts for p in result.poses]).reshape(-1, 2, 3)
                out[f"{key}_region"] = result.region_indices
                out[f"{key}_scores"] = result.point_scores
                box = result.bounding_box
                out[f"{key}_box"] = np.concatenate([box.center, box.extents, box.rotation.ravel()])
                out[f"{key}_cloud"] = np.array([result.cloud.kept, result.cloud.outliers])
    out.update(_scores())
    np.savez(path, **out)
    print(f"{len(cases)} scenes, {len(out)} arrays -> {path}")


def _scores() -> dict[str, np.ndarray]:
    """Re-score ``bench/score_cost.py``'s candidates on the first four scenes, two hands each."""
    from score_cost import candidates  # this script's folder is on the path

    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.gripper_catalogue import GRIPPERS
    from service.planner.rescore import score_grasps
    from service.planner.types import PlanOptions

    out: dict[str, np.ndarray] = {}
    for index, (extents, noise, strays) in enumerate(SCENES + SCENES[:1]):
        scene = sensor_scene(
            extents=extents, n=20000 if index % 2 == 0 else 4000, noise=noise, outliers=strays, seed=index
        )
        grasps = candidates(150, seed=index)
        for hand in ("franka_panda_hand", "robotiq_2f_140"):
            result = score_grasps(
                scene.points,
                scene.truth.screw,
                grasps,
                PlanOptions(env_contacts=scene.truth.env, gripper=GRIPPERS[hand]),
            )
            found = sorted(result.candidates, key=lambda c: c.index)
            key = f"score_{index}_{hand}"
            out[f"{key}_rank"] = np.array([c.rank for c in found])
            out[f"{key}_reason"] = np.array([c.reason or "" for c in found])
            out[f"{key}_detail"] = np.array([c.detail or "" for c in found])
            out[f"{key}_eta"] = np.array([np.nan if c.eta is None else c.eta for c in found])
            for name in ("opening", "width", "contacts", "normals"):
                out[f"{key}_{name}"] = np.array([getattr(c, name) for c in found])
    return out


def compare(first: str, second: str, atol: float = 0.0) -> int:
    """Print every array that differs; the number of them."""
    a, b = np.load(first), np.load(second)
    bad = 0
    for key in sorted(set(a.files) | set(b.files)):
        if key not in a.files or key not in b.files:
            print(f"only in one: {key}")
            bad += 1
            continue
        x, y = a[key], b[key]
        if x.dtype.kind in "US" or y.dtype.kind in "US":
            same = str(x) == str(y)
        else:
            same = x.shape == y.shape and bool(np.allclose(x, y, rtol=0.0, atol=atol, equal_nan=True))
        if not same:
            print(f"differs: {key}")
            bad += 1
    print(f"{bad} of {len(a.files)} arrays differ")
    return bad


def main() -> None:
    """``dump OUT`` or ``compare A B``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("dump").add_argument("out")
    cmp = sub.add_parser("compare")
    cmp.add_argument("first")
    cmp.add_argument("second")
    cmp.add_argument("--atol", type=float, default=0.0, help="Numbers may differ by this much (default: not at all).")
    args = parser.parse_args()
    if args.command == "dump":
        dump(args.out)
    else:
        sys.exit(1 if compare(args.first, args.second, args.atol) else 0)


if __name__ == "__main__":
    main()
