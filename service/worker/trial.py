"""Trial files: one JSON document per trial (format ``screwgrasp.trial``, version 1; docs/fge.md).

The wire schema is :class:`service.worker.schemas.TrialIn`; :class:`Trial` is the decoded domain form the
worker evaluates (points as an array, the screw and planner options validated).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pydantic
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.screw import Screw
from service.planner.types import PlanOptions
from service.validation import error_from_validation
from service.worker.schemas import TrialIn

Array = NDArray[np.float64]

#: Default (k, m) of DESIGN.md section 6 by the trial's source.
DEFAULT_KM: dict[str, tuple[int, int]] = {"simulated": (10, 100), "real": (5, 50)}


@dataclass(frozen=True)
class Trial:
    """A decoded trial.

    Attributes:
        trial_id: Unique name of the trial (the results are keyed by it).
        object: Object name.
        task: Task name (pivot, pour, screw, random, ...).
        seed: Seed of the random baseline.
        source: ``simulated`` or ``real`` (sets the default k and m).
        points: The cloud, shape (N, 3), metres, in the trial's frame.
        frame_id: Name of that frame.
        screw: The task screw in that frame.
        options: Planner options (up, environment contacts, grid, gripper).
        response: The service's plan response when the trial carries one.
        meta: Free-form data of the producer (the harness's outcome).
    """

    trial_id: str
    object: str
    task: str
    seed: int
    source: Literal["simulated", "real"]
    points: Array
    frame_id: str
    screw: Screw
    options: PlanOptions
    response: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def k_m(self, k: int | None = None, m: int | None = None) -> tuple[int, int]:
        """``(k, m)``: the given values, else the defaults for the trial's source."""
        dk, dm = DEFAULT_KM[self.source]
        return (dk if k is None else k), (dm if m is None else m)


def parse_trial(text: str | bytes, name: str = "trial") -> TrialIn:
    """Validate a trial document.

    Args:
        text: The JSON document.
        name: What to call it in errors (a file name).

    Raises:
        InvalidInputError: not a valid ``screwgrasp.trial`` document (the message names the field).
    """
    try:
        return TrialIn.model_validate_json(text)
    except pydantic.ValidationError as exc:
        raise error_from_validation(exc, document=name) from exc


def read_trial(path: str | Path) -> TrialIn:
    """Read and validate one trial file."""
    p = Path(path)
    return parse_trial(p.read_bytes(), p.name)


def list_trials(directory: str | Path) -> list[Path]:
    """The trial files (``*.json``) of a directory, sorted by name.

    Raises:
        InvalidInputError: the directory does not exist or holds no trial.
    """
    d = Path(directory)
    if not d.is_dir():
        raise InvalidInputError(f"{d} is not a directory of trial files", field="trials")
    files = sorted(p for p in d.glob("*.json") if p.is_file())
    if not files:
        raise InvalidInputError(f"{d} holds no trial files (*.json); see docs/fge.md for the format", field="trials")
    return files
