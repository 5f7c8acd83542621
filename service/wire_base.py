"""What every wire schema shares: the base model (unknown fields refused), 3-vectors, environment contacts."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from screwmetric.socp.problem import MetricParams

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]

#: The SOCP's defaults (DESIGN.md), which the schemas' defaults repeat.
DEFAULTS = MetricParams()


class WireModel(BaseModel):
    """Base of every wire model: unknown fields are an error, values are not coerced from strings."""

    model_config = ConfigDict(extra="forbid", strict=False, allow_inf_nan=False)


class EnvContactIn(WireModel):
    """One environment point contact (e.g. an end of a pivot edge on the table)."""

    point: Vec3 = Field(description="Contact point e_k in {O}, metres.")
    normal: Vec3 = Field(description="Inward unit normal v_k (into the object), in {O}.")
