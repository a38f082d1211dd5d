"""Where the shipped MJCF models live, installed or in a source checkout."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def models_dir() -> Path:
    """The ``models/`` folder: inside the installed package, else at the checkout's top."""
    for candidate in (_PACKAGE / "models", _PACKAGE.parent / "models"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("apf_mj's models/ folder is missing from this installation")


def default_robot() -> Path:
    """The reference robot, ``models/diffbot/diffbot.xml``."""
    return models_dir() / "diffbot" / "diffbot.xml"


def builtin_worlds() -> dict[str, Path]:
    """Shipped worlds by name (file stem), e.g. ``clutter``."""
    return {p.stem: p for p in sorted((models_dir() / "worlds").glob("*.xml"))}
