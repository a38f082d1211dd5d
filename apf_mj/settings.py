"""Named settings from the command line (``--set NAME=VALUE``) onto frozen dataclasses."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

from apf_mj.errors import ParameterError

T = TypeVar("T")


def field_names(instance: Any) -> tuple[str, ...]:
    """Names of a dataclass's fields, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(instance))


def override(instances: Sequence[Any], values: Mapping[str, str | float]) -> list[Any]:
    """Copies of frozen dataclasses with some fields replaced by name.

    Each name must belong to exactly one of ``instances``; string values are parsed as numbers.
    The dataclasses validate the result.

    Raises:
        ParameterError: A name is unknown or a value is not a number (or out of range).
    """
    owners: dict[str, int] = {}
    for index, instance in enumerate(instances):
        for name in field_names(instance):
            owners.setdefault(name, index)
    changes: list[dict[str, float]] = [{} for _ in instances]
    for name, raw in values.items():
        if name not in owners:
            raise ParameterError(f"unknown parameter {name!r}; known: {', '.join(owners)}")
        current = getattr(instances[owners[name]], name)
        try:
            value = int(raw) if isinstance(current, int) and not isinstance(current, bool) \
                else float(raw)
        except (TypeError, ValueError):
            kind = "a whole number" if isinstance(current, int) else "a number"
            raise ParameterError(f"parameter {name} must be {kind}, got {raw!r}") from None
        changes[owners[name]][name] = value
    return [dataclasses.replace(instance, **change) if change else instance
            for instance, change in zip(instances, changes, strict=True)]
