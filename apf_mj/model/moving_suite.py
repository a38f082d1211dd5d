"""The generated suites of moving worlds, made on demand as the indoor ones are.

- ``dynabarn`` (seeds 0-29, held out) and ``dynabarn-tuning`` (seeds 1000-1029): DynaBARN-like
  worlds (:func:`~apf_mj.model.moving_worlds.dynabarn`): the BARN challenge's dynamic start
  and goal, 20 m apart, across a 20 x 20 m box where 2-5 cylinders of 0.5 m radius run at
  0.3-1.5 m/s.
- ``dynamic`` (seeds 0-29, held out) and ``dynamic-tuning`` (seeds 1000-1029): the compact
  variant, seven times as crowded: static BARN's start and goal, 10 m apart, the same
  cylinders in an 8 x 7 m box between them.
- ``people`` (seeds 0-29, held out) and ``people-tuning`` (seeds 1000-1029): indoor layouts
  of 12-20 m with 5-10 people walking between rooms at 0.5-1.5 m/s (:func:`recipe`).

Report results on the held-out ones; tune on the others. The worlds are written on first use
into ``logs/suites/<suite>-v<VERSION>/`` with a manifest of their hashes
(:func:`~apf_mj.model.indoor_suite.materialise`).
"""

from __future__ import annotations

from pathlib import Path

from apf_mj.model.indoor import IndoorParams
from apf_mj.model.indoor_suite import materialise
from apf_mj.model.layouts import LAYOUTS
from apf_mj.model.moving_worlds import MoverParams, dynabarn, indoor_with_people

VERSION = 2
"""Version of the generated moving worlds; bump it when their generators' output changes."""

SEEDS: dict[str, range] = {
    "dynabarn": range(0, 30),
    "dynabarn-tuning": range(1000, 1030),
    "dynamic": range(0, 30),
    "dynamic-tuning": range(1000, 1030),
    "people": range(0, 30),
    "people-tuning": range(1000, 1030),
}
"""Seeds of each suite: the ones without ``-tuning`` are held out."""

SIZES = (12.0, 16.0, 20.0)
"""World sides the people suites cycle through [m]."""


def recipe(seed: int) -> tuple[IndoorParams, MoverParams]:
    """The indoor world and the people of the people suites' world of ``seed``.

    The layouts take turns, the sizes cycle every four seeds, and 5 + ``seed`` mod 6 people
    walk at 0.5-1.5 m/s.
    """
    layout = list(LAYOUTS)[seed % len(LAYOUTS)]
    size = SIZES[(seed // len(LAYOUTS)) % len(SIZES)]
    return IndoorParams(layout=layout, size=size), MoverParams(5 + seed % 6, (0.5, 1.5))


def _people_name(seed: int) -> str:
    return f"people_{recipe(seed)[0].layout}_{seed:04d}.xml"


def _people_text(seed: int) -> str:
    return indoor_with_people(seed, *recipe(seed))[0]


def _dynabarn_name(seed: int) -> str:
    return f"dynabarn_{seed:04d}.xml"


def _dynabarn_text(seed: int) -> str:
    return dynabarn(seed)[0]


def _compact_text(seed: int) -> str:
    return dynabarn(seed, compact=True)[0]


def suite_files(name: str) -> list[Path]:
    """The world files of the moving suite ``name``, made on first use.

    Raises:
        KeyError: ``name`` is not a moving suite.
    """
    seeds = SEEDS[name]
    folder = Path.cwd() / "logs" / "suites" / f"{name}-v{VERSION}"
    if name.startswith("people"):
        return materialise(seeds, folder, name, _people_name, _people_text, VERSION)
    text = _dynabarn_text if name.startswith("dynabarn") else _compact_text
    return materialise(seeds, folder, name, _dynabarn_name, text, VERSION)
