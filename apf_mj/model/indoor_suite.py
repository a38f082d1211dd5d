"""The generated indoor suites: ``indoor`` (held out) and ``indoor-tuning``, made on demand.

Each suite is a list of seeds; the seed alone fixes its world's layout and size
(:func:`recipe`): the layouts take turns (rooms, office, maze, hall), and the sizes cycle
through :data:`SIZES` every four seeds, so every layout comes in every size.

- ``indoor``, seeds 0-99: the held-out suite that results are reported on. Do not tune on it.
- ``indoor-tuning``, seeds 1000-1099: the same recipe on other seeds, for development and tuning.
  One of its worlds is also ``apf-mj world random --layout L --size M --seed S``.

The worlds are written on first use into ``logs/suites/<suite>-v<VERSION>/`` under the working
folder, with a ``manifest.json`` of each file's SHA-256; a later use takes the files whose hash
still matches and rewrites the others. :data:`VERSION` changes whenever the generator's output
does, so an old cache is never mistaken for the current suite.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path

from tqdm import tqdm

from apf_mj.model.indoor import IndoorParams, generate, world_xml
from apf_mj.model.layouts import LAYOUTS
from apf_mj.model.mjcf import write_whole

VERSION = 1
"""Version of the generated worlds; bump it when the generator's output changes."""

SIZES = (12.0, 16.0, 20.0, 24.0, 30.0, 40.0)
"""World sides the suites cycle through [m]."""

SEEDS: dict[str, range] = {
    "indoor": range(0, 100),
    "indoor-tuning": range(1000, 1100),
}
"""Seeds of each generated suite: ``indoor`` is held out, ``indoor-tuning`` is for tuning."""


def recipe(seed: int) -> IndoorParams:
    """The parameters of the suite world of ``seed``: its layout and size, the rest default."""
    layout = list(LAYOUTS)[seed % len(LAYOUTS)]
    return IndoorParams(layout=layout, size=SIZES[(seed // len(LAYOUTS)) % len(SIZES)])


def cache_dir(name: str) -> Path:
    """Where the worlds of suite ``name`` are kept: ``logs/suites/<name>-v<VERSION>``."""
    return Path.cwd() / "logs" / "suites" / f"{name}-v{VERSION}"


def _digest(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def _name(seed: int) -> str:
    return f"{recipe(seed).layout}_{seed:04d}.xml"


def _text(seed: int) -> str:
    return world_xml(generate(seed, recipe(seed)))


def materialise(seeds: Sequence[int], folder: Path, label: str = "indoor",
                name: Callable[[int], str] = _name, text_of: Callable[[int], str] = _text,
                version: int = VERSION) -> list[Path]:
    """The world files of ``seeds`` in ``folder``, generating those missing or changed.

    Args:
        seeds: The worlds' seeds (see :func:`recipe`).
        folder: Where to keep them; made if missing.
        label: How the progress bar names the suite.
        name: The file name of a seed's world (by default the indoor suites').
        text_of: The MJCF text of a seed's world.
        version: The generator's version, for the manifest.

    Returns:
        The files, in the order of ``seeds``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    manifest_path = folder / "manifest.json"
    try:
        manifest = json.loads(manifest_path.read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        manifest = {}
    paths = {seed: folder / name(seed) for seed in seeds}
    stale = [seed for seed, path in paths.items()
             if manifest.get(path.name) is None or manifest.get(path.name) != _digest(path)]
    for seed in tqdm(stale, desc=f"generating {label} worlds", unit="world", disable=None,
                     leave=False):
        text = text_of(seed)
        write_whole(paths[seed], text, overwrite=True)
        manifest[paths[seed].name] = hashlib.sha256(text.encode()).hexdigest()
    if stale:
        write_whole(manifest_path, json.dumps({"version": version, "files": manifest},
                                              indent=1, sort_keys=True) + "\n",
                    overwrite=True, label="suite manifest")
    return [paths[seed] for seed in seeds]


def suite_files(name: str) -> list[Path]:
    """The world files of the generated suite ``name``, made on first use.

    Raises:
        KeyError: ``name`` is not a generated suite.
    """
    return materialise(SEEDS[name], cache_dir(name), name)
