"""What every batch job on Dask shares: the client (a scheduler or a LocalCluster) and the manifest.

Used by ``screwgrasp datagen`` (:mod:`models.data.generate`) and ``screwgrasp fge run``
(:mod:`service.worker.batch`): both write one output directory that a rerun finishes, and both
refuse to mix two runs made with different settings in it.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from screwmetric.errors import InvalidInputError


def check_manifest(out: Path, manifest: dict[str, Any], what: str = "run") -> None:
    """Write ``out/manifest.json``, or check that the one there has the same settings.

    Args:
        out: The output directory.
        manifest: The settings of this run (plain JSON).
        what: What the directory holds, for the error message (``dataset``, ``evaluation``).

    Raises:
        InvalidInputError: ``out`` holds a run made with other settings.
    """
    path = out / "manifest.json"
    if path.exists():
        old = json.loads(path.read_text())
        if old != manifest:
            raise InvalidInputError(
                f"{out} holds a {what} made with other settings ({old}); use another --out or the same settings",
                field="out",
            )
    else:
        path.write_text(json.dumps(manifest, indent=2) + "\n")


def dask_client(scheduler: str | None, workers: int) -> tuple[Any, Any]:
    """A Dask client on ``scheduler``, or on a new LocalCluster of ``workers`` single-threaded processes.

    Returns:
        ``(client, cluster)``; ``cluster`` is ``None`` for an external scheduler (close both).
    """
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout=30), None
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.CRITICAL,
    )
    return Client(cluster), cluster
