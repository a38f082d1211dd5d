"""Parameters of many runs as arrays over the runs, for the kernels.

A frozen parameter dataclass describes one run. The kernels take its stack: a NamedTuple of
the same fields, each a read-only float array with one entry per run, so one call serves every
run, and a kernel reads each setting by its name. Each parameter module makes the stack type
of its dataclass once, with :func:`stack_type`.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
from collections.abc import Sequence
from typing import Any

import numpy as np

_TYPES: dict[type, type] = {}


def stack_type(kind: type, name: str) -> type:
    """The NamedTuple type ``name`` of dataclass ``kind``'s fields stacked over runs.

    Made once per dataclass by its own module, which must bind it to ``name`` (numba's cache
    finds the type by its module and name).
    """
    made = collections.namedtuple(name, [f.name for f in dataclasses.fields(kind)],  # type: ignore[misc]
                                  module=kind.__module__)
    _TYPES[kind] = made
    return made


def stack(items: Sequence[Any]) -> Any:
    """Stack the numeric fields of same-type parameter dataclasses, one per run."""
    if not items:
        raise ValueError("stack needs at least one item")
    kind = type(items[0])
    arrays = []
    for f in dataclasses.fields(kind):
        array = np.array([getattr(i, f.name) for i in items], dtype=float)
        array.setflags(write=False)
        arrays.append(array)
    return _TYPES[kind](*arrays)


def runs(stacked: Any) -> int:
    """Number of runs in a stack."""
    return len(stacked[0])


def take(stacked: Any, index: np.ndarray) -> Any:
    """The stack of the runs at indices ``index``, in that order."""
    arrays = []
    for array in stacked:
        picked = array[index]
        picked.setflags(write=False)
        arrays.append(picked)
    return type(stacked)(*arrays)


@functools.lru_cache(maxsize=128)
def stack_one(item: Any) -> Any:
    """A stack of one run; cached, since frozen parameters are hashable."""
    return stack([item])
