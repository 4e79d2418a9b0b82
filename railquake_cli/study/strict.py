"""The base of the study file's schema: strict (no unknown keys), frozen, and no booleans where
numbers are expected."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, field_validator


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @field_validator("*", mode="before")
    @classmethod
    def _booleans_are_not_numbers(cls, value: Any, info: Any) -> Any:
        """``true``/``false`` where a number is expected is refused (pydantic would read it
        as 1/0): ``speeds_kmh: [true]`` is a mistake, not 1 km/h."""
        field_ = cls.model_fields.get(info.field_name) if info.field_name else None
        kind = str(field_.annotation) if field_ is not None else ""
        if "bool" in kind or not ("float" in kind or "int" in kind) or "dict" in kind:
            return value
        if isinstance(value, bool) or (
            isinstance(value, list) and any(isinstance(v, bool) for v in value)
        ):
            raise ValueError("true/false where a number is expected; expected a number")
        return value
