"""Requests to a run from outside it (a live viewer), taken at its next controller update.

A viewer's thread posts new settings or a new goal; the loop's thread takes them before the
next update, so a request never lands halfway through one. Settings are checked when posted
(:meth:`apf_mj.nav.controller.Controller.tuned`), so taking them cannot fail.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np


class Requests(NamedTuple):
    """What was asked since the last update.

    Attributes:
        settings: Settings by name, the latest value of each (empty if none).
        goal: The latest new goal (2,) [m], or None.
    """

    settings: dict[str, float]
    goal: np.ndarray | None


class Inbox:
    """A thread-safe box of requests for one run."""

    def __init__(self) -> None:
        """An empty box."""
        self._lock = threading.Lock()
        self._settings: dict[str, float] = {}
        self._goal: np.ndarray | None = None

    def post_settings(self, values: Mapping[str, float]) -> None:
        """Ask for settings by name; a later value of a name replaces an earlier one."""
        with self._lock:
            self._settings.update(values)

    def post_goal(self, goal: np.ndarray) -> None:
        """Ask for a new goal (2,) [m]; a later goal replaces an earlier one."""
        with self._lock:
            self._goal = np.asarray(goal, dtype=float).reshape(2).copy()

    def take(self) -> Requests | None:
        """What was asked since the last call, or None if nothing was; the box is emptied."""
        with self._lock:
            if not self._settings and self._goal is None:
                return None
            taken = Requests(self._settings, self._goal)
            self._settings, self._goal = {}, None
            return taken
