"""Printing results and errors the same way in every command."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import orjson
import pydantic
import typer

from screwmetric.errors import RequestError, ScrewGraspError


def print_json(payload: Any) -> None:
    """Write one JSON document (orjson, numpy arrays allowed) and a newline to stdout."""
    sys.stdout.write(orjson.dumps(payload, option=orjson.OPT_SERIALIZE_NUMPY).decode())
    sys.stdout.write("\n")
    sys.stdout.flush()


def print_fields(fields: dict[str, Any], digits: int = 4) -> None:
    """Print ``key: value`` lines, keys right-aligned, floats to ``digits`` significant digits."""
    width = max((len(k) for k in fields), default=0)
    for key, value in fields.items():
        text = f"{value:.{digits}g}" if isinstance(value, float) else str(value)
        typer.echo(f"{key:>{width}}: {text}")


@contextmanager
def reported_errors(as_json: bool) -> Iterator[None]:
    """Turn the project's errors into a printed error and exit code 2 (1 for server-side faults).

    With ``as_json`` the error is printed to stdout as ``{"error": {"code", "message", "field"}}``
    (the HTTP body of DESIGN.md section 9), otherwise as one line on stderr.
    """
    try:
        yield
    except pydantic.ValidationError as exc:
        from service.validation import error_from_validation

        _report(error_from_validation(exc), as_json)
    except ScrewGraspError as exc:
        _report(exc, as_json)


def _report(exc: ScrewGraspError, as_json: bool) -> None:
    if as_json:
        print_json({"error": exc.to_dict()})
    else:
        where = f" [{exc.field}]" if exc.field else ""
        typer.echo(f"error ({exc.code}){where}: {exc.message}", err=True)
    raise typer.Exit(code=2 if isinstance(exc, RequestError) else 1)


@contextmanager
def progress_bar(total: int, description: str) -> Iterator[Callable[[int], None]]:
    """A progress bar on stderr (tqdm, as the library's jobs use) for the ``with`` block, gone after it.

    Yields:
        ``advance(n)``: move the bar on by ``n``.
    """
    from tqdm import tqdm

    bar = tqdm(total=total, desc=description, leave=False)
    try:
        yield bar.update
    finally:
        bar.close()
