"""Where the shipped MJCF models live, installed or in a source checkout."""

from __future__ import annotations

from pathlib import Path

from apf_mj.errors import InputError

_PACKAGE = Path(__file__).resolve().parent.parent


def models_dir() -> Path:
    """The ``models/`` folder: inside the installed package, else at the checkout's top."""
    for candidate in (_PACKAGE / "models", _PACKAGE.parent / "models"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("apf_mj's models/ folder is missing from this installation")


def profiles_dir() -> Path:
    """The ``profiles/`` folder of settings profiles, installed or in a checkout."""
    for candidate in (_PACKAGE / "data" / "profiles", _PACKAGE.parent / "profiles"):
        if candidate.is_dir():
            return candidate
    return _PACKAGE.parent / "profiles"


def default_robot() -> Path:
    """The reference robot, ``models/diffbot/diffbot.xml``."""
    return models_dir() / "diffbot" / "diffbot.xml"


def builtin_worlds() -> dict[str, Path]:
    """Shipped worlds by name (file stem), e.g. ``clutter``."""
    return {p.stem: p for p in sorted((models_dir() / "worlds").glob("*.xml"))}


SUITES: dict[str, tuple[str, ...]] = {
    "paper": ("paper_env1", "paper_env2", "paper_env3"),
    "traps": ("u_trap", "canyon", "narrow_gap", "corridor", "symmetric", "gnron"),
    "basic": ("empty", "clutter", "gnron"),
}
"""Named suites of shipped worlds; ``all`` is every shipped world."""


def suite_worlds(name: str) -> list[Path] | None:
    """The worlds of a named suite (``paper``, ``traps``, ``basic``, ``all``), or None."""
    worlds = builtin_worlds()
    if name == "all":
        return list(worlds.values())
    if name in SUITES:
        return [worlds[w] for w in SUITES[name]]
    return None


def file_or_shipped(text: str, shipped: dict[str, Path], label: str, kind: str) -> Path:
    """``text`` if it names an existing file, else the shipped item of that name.

    Args:
        text: A path or a shipped item's name.
        shipped: Shipped items by name.
        label: How the message names the input, e.g. ``world file`` or ``--profile``.
        kind: What the shipped items are, e.g. ``built-in world``.

    Raises:
        InputError: Neither; the message lists the shipped names.
    """
    path = Path(text)
    if path.is_file():
        return path
    if text in shipped:
        return shipped[text]
    raise InputError(f"{label} {text}: no such file, and no {kind} of that name "
                     f"({kind.split()[0]}: {', '.join(shipped) or 'none'})")
