"""Parameters of many runs, one row per run, for the kernels.

A frozen parameter dataclass describes one run. The kernels take its stack: a read-only NumPy
structured array of shape (B,), one row per run, whose fields are the dataclass's fields as
floats, so one call serves every run and a kernel reads each setting by its name
(``heading[b].cruise_speed``; ``stack["cruise_speed"]`` in NumPy). Each parameter module makes
the stack type of its dataclass once, with :func:`stack_type`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import Any

import numpy as np

_TYPES: dict[type, np.dtype] = {}


def stack_type(kind: type) -> np.dtype:
    """The row type of dataclass ``kind`` stacked over runs: each of its fields a float."""
    made = np.dtype([(f.name, np.float64) for f in dataclasses.fields(kind)])
    _TYPES[kind] = made
    return made


def stack(items: Sequence[Any]) -> np.ndarray:
    """Stack the numeric fields of same-type parameter dataclasses, one row per run."""
    if not items:
        raise ValueError("stack needs at least one item")
    kind = type(items[0])
    stacked = np.empty(len(items), dtype=_TYPES[kind])
    for f in dataclasses.fields(kind):
        stacked[f.name] = [getattr(i, f.name) for i in items]
    stacked.setflags(write=False)
    return stacked


def runs(stacked: np.ndarray) -> int:
    """Number of runs in a stack."""
    return len(stacked)


def take(stacked: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The stack of the runs at indices ``index``, in that order."""
    picked = stacked[index]
    picked.setflags(write=False)
    return picked


@functools.lru_cache(maxsize=128)
def stack_one(item: Any) -> np.ndarray:
    """A stack of one run; cached, since frozen parameters are hashable."""
    return stack([item])
