"""Checks that the numeric fields of a settings dataclass are usable numbers."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from typing import Any

from apf_mj.errors import ParameterError


def check_numbers(instance: Any, non_negative: Iterable[str] = (), label: str = "parameter",
                  only: Iterable[str] | None = None) -> None:
    """Every field must be a finite number, > 0 unless named in ``non_negative`` (>= 0).

    Args:
        instance: A dataclass instance.
        non_negative: Fields allowed to be zero.
        label: Word the message starts with, e.g. ``parameter``.
        only: Check just these fields (default: all).

    Raises:
        ParameterError: Naming the field and what is wrong with its value.
    """
    zero_ok = set(non_negative)
    names = list(only) if only is not None else [f.name for f in dataclasses.fields(instance)]
    for name in names:
        value = getattr(instance, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{label} {name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ParameterError(f"{label} {name} must be finite, got {value}")
        if name in zero_ok:
            if value < 0:
                raise ParameterError(f"{label} {name} must be >= 0, got {value}")
        elif value <= 0:
            raise ParameterError(f"{label} {name} must be > 0, got {value}")
