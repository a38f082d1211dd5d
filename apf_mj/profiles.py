"""Settings profiles: named TOML files of settings, shipped in ``profiles/`` or your own.

A profile is a TOML file with a ``[settings]`` table of setting names and numbers, the same
names ``--set`` takes::

    [settings]
    eta = 0.3
    cruise_speed = 1.2
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from apf_mj.errors import InputError, ParameterError
from apf_mj.model.resources import file_or_shipped, profiles_dir
from apf_mj.nav.methods import Settings


def shipped_profiles() -> dict[str, Path]:
    """Shipped profiles by name."""
    return {p.stem: p for p in sorted(profiles_dir().glob("*.toml"))}


def profile_path(name: str) -> Path:
    """The file of a shipped profile's name, or ``name`` itself if it is a file.

    Raises:
        InputError: Neither a shipped profile nor a file.
    """
    return file_or_shipped(name, shipped_profiles(), "profile", "shipped profile")


def load_profile(name: str, base: Settings | None = None) -> Settings:
    """``base`` (default settings if None) with a profile's settings applied.

    Raises:
        InputError: The profile is missing, not valid TOML, has no ``[settings]`` table or
            anything outside it, or sets something unknown, out of range or given as a string
            (``eta = "1.5"``: a number in quotes, which ``--set`` would parse but a file need
            not).
    """
    path = profile_path(name)
    try:
        # A byte order mark, which some editors write first, is no TOML but means no harm.
        data = tomllib.loads(path.read_bytes().decode("utf-8-sig"))
    except OSError as exc:
        raise InputError(f"profile {path}: cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"profile {path}: not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"profile {path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise InputError(f"profile {path}: nested too deeply to be a profile") from None
    outside = [key for key in data if key != "settings"]
    if outside:  # a setting above [settings] (or a table of another name) would do nothing
        raise InputError(f"profile {path}: {outside[0]!r} is outside the [settings] table; a "
                         "profile is read from [settings] only")
    if "settings" not in data:
        raise InputError(f"profile {path}: no [settings] table; a profile's settings go "
                         "under [settings]")
    values = data["settings"]
    if not isinstance(values, dict):
        raise InputError(f"profile {path}: [settings] must be a table of names and numbers")
    try:  # numbers, as TOML has them: eta = "1.5" is no number (--set's text is parsed)
        return (base or Settings()).with_values(values, text=False)
    except ParameterError as exc:
        raise InputError(f"profile {path}: {exc}") from None
