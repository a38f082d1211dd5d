"""The generated suites of multi-robot scenes, made on demand as the indoor ones are.

- ``swap`` (seeds 0-9, held out) and ``swap-tuning`` (seeds 1000-1009): two robots swapping
  places through a 1.2 m door (:func:`~apf_mj.model.fleet_scenes.swap`).
- ``circle`` (seeds 0-9) and ``circle-tuning`` (seeds 1000-1009): eight robots crossing a
  circle to their antipodes (:func:`~apf_mj.model.fleet_scenes.circle`).
- ``corridor`` (seeds 0-9) and ``corridor-tuning`` (seeds 1000-1009): two robots passing in
  a corridor (:func:`~apf_mj.model.fleet_scenes.corridor`).

Report results on the held-out ones; tune on the others. The worlds are written on first use
into ``logs/suites/<suite>-v<VERSION>/`` with a manifest of their hashes
(:func:`~apf_mj.model.indoor_suite.materialise`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from apf_mj.model import fleet_scenes
from apf_mj.model.indoor_suite import materialise

VERSION = 1
"""Version of the generated scenes; bump it when their generators' output changes."""

SEEDS: dict[str, range] = {
    "swap": range(0, 10),
    "swap-tuning": range(1000, 1010),
    "circle": range(0, 10),
    "circle-tuning": range(1000, 1010),
    "corridor": range(0, 10),
    "corridor-tuning": range(1000, 1010),
}
"""Seeds of each suite: the ones without ``-tuning`` are held out."""

SCENES: dict[str, Callable[[int], str]] = {
    "swap": fleet_scenes.swap,
    "circle": lambda seed: fleet_scenes.circle(seed, 8),
    "corridor": fleet_scenes.corridor,
}
"""The scene of each family of suites, by seed."""


def suite_files(name: str) -> list[Path]:
    """The world files of the multi-robot suite ``name``, made on first use.

    Raises:
        KeyError: ``name`` is not a multi-robot suite.
    """
    seeds = SEEDS[name]
    scene = name.removesuffix("-tuning")
    make = SCENES[scene]
    folder = Path.cwd() / "logs" / "suites" / f"{name}-v{VERSION}"
    return materialise(seeds, folder, name, lambda seed: f"{scene}_{seed:04d}.xml", make,
                       VERSION)
