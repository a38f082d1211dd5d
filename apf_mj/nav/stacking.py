"""Parameters of many runs as arrays over the runs, for the batched kernels.

A frozen parameter dataclass describes one run. The vectorised kernels take a :class:`Stack`: the
same fields, each an array with one entry per run, so one NumPy call serves every run.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import Any

import numpy as np


class Stack:
    """Read-only fields, each a float array of shape (B,), one entry per run."""

    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        """Hold ``arrays`` by field name."""
        for array in arrays.values():
            array.setflags(write=False)
        self.__dict__.update(arrays)

    def __len__(self) -> int:
        """Number of runs."""
        return len(next(iter(self.__dict__.values())))

    def take(self, runs: np.ndarray) -> Stack:
        """The stack of the runs at indices ``runs``."""
        return Stack({name: array[runs] for name, array in self.__dict__.items()})

    def __getattr__(self, name: str) -> np.ndarray:
        """Every field was set in ``__init__``; anything else is an error."""
        raise AttributeError(f"stacked parameters have no field {name!r}")


def stack(items: Sequence[Any]) -> Stack:
    """Stack the numeric fields of same-type parameter dataclasses, one per run."""
    if not items:
        raise ValueError("stack needs at least one item")
    names = [f.name for f in dataclasses.fields(items[0])]
    return Stack({name: np.array([getattr(i, name) for i in items], dtype=float)
                  for name in names})


@functools.lru_cache(maxsize=128)
def stack_one(item: Any) -> Stack:
    """A stack of one run; cached, since frozen parameters are hashable."""
    return stack([item])
