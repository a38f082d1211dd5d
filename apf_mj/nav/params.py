"""Parameters by name: ``NAME=VALUE`` overrides onto frozen dataclasses, and their number checks."""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any, TypeVar

from apf_mj.errors import ParameterError, did_you_mean

T = TypeVar("T")


def field_names(instance: Any) -> tuple[str, ...]:
    """Names of a dataclass's fields, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(instance))


def factory_kinds(instance: Any) -> Iterator[tuple[str, object, type]]:
    """Each field of the dataclass ``instance`` made by a default factory: name, value, kind.

    The kind is the factory where it is a class, else the type of what it makes: what a
    value given in its place must be (a settings group, a controller's parts).
    """
    for part in dataclasses.fields(instance):
        factory = part.default_factory
        if factory is not dataclasses.MISSING:
            kind = factory if isinstance(factory, type) else type(factory())
            yield part.name, getattr(instance, part.name), kind


def override(instances: Sequence[Any], values: Mapping[str, str | float],
             text: bool = True) -> list[Any]:
    """Copies of frozen dataclasses with some fields replaced by name.

    Each name must belong to exactly one of ``instances``; string values are parsed as numbers
    if ``text`` (``--set``'s, text by nature), and refused if not (a profile's, the Python
    API's: ``eta = "1.5"`` is a number in quotes). The dataclasses validate the result.

    Raises:
        ParameterError: A name is unknown or a value is not a number (or out of range).
    """
    if not isinstance(values, Mapping):  # a list of pairs, a "name=value" string
        raise ParameterError(f"settings must be a mapping of names to numbers, not "
                             f"{type(values).__name__}")
    owners: dict[str, int] = {}
    for index, instance in enumerate(instances):
        for name in field_names(instance):
            owners.setdefault(name, index)
    changes: list[dict[str, float]] = [{} for _ in instances]
    for name, raw in values.items():
        if name not in owners:
            raise ParameterError(f"unknown parameter {name!r}{meant_as(name, owners)}"
                                 f"; known: {', '.join(owners)}")
        current = getattr(instances[owners[name]], name)
        kind = "a whole number" if isinstance(current, int) else "a number"
        if isinstance(raw, str) and not text:
            raise ParameterError(f"parameter {name} must be {kind}, not the string {raw!r}; "
                                 "write it without quotes", name)
        try:
            whole = isinstance(current, int) and not isinstance(current, bool)
            if isinstance(raw, bool):  # TOML's true is no number, though Python takes it as 1
                raise TypeError(raw)
            value = float(plain_number(raw) if isinstance(raw, str) else raw)
            if whole:
                if not value.is_integer():
                    raise ValueError(raw)
                # Digits exactly (a float has 53 bits); 1e3 as the whole number it is.
                digits = isinstance(raw, str) and raw.strip().lstrip("+-").isdigit()
                value = int(raw) if digits or isinstance(raw, int) else int(value)
        except (TypeError, ValueError, OverflowError):
            raise ParameterError(f"parameter {name} must be {kind}, got {shown_number(raw)}") \
                from None
        changes[owners[name]][name] = value
    return [dataclasses.replace(instance, **change) if change else instance
            for instance, change in zip(instances, changes, strict=True)]


def meant_as(name: object, known: Iterable[str], aside: bool = True) -> str:
    """What an unknown parameter ``name`` was likely meant as, for its error.

    A name with a group before it (``apf.eta``, ``heading/cruise_speed``, ``foo.eta``) was
    meant as the name alone, if that is a parameter: parameters are named without their group
    (``eta``); else the nearest of ``known``. Said as :func:`~apf_mj.errors.did_you_mean`
    says it, ``aside`` or not.
    """
    last = re.split(r"[./:]", str(name).strip())[-1]
    if last != str(name).strip() and last in set(known):
        said = f"parameters are named without a group: did you mean {last!r}?"
        return f" ({said})" if aside else f"; {said}"
    return did_you_mean(name, known, aside)


PLAIN = "a number is typed in ASCII digits, without '_'"
"""What :func:`plain_number` asks of a number typed as text."""


def _plain(text: str) -> bool:
    core = text.strip()  # space around it, of any kind, as float() and int() allow
    return core.isascii() and "_" not in core


def plain_number(text: str) -> str:
    """``text``, if a number may be typed so: in ASCII, without ``_``; else a ValueError.

    Python's ``float()`` and ``int()`` also read the digits of other scripts (``١٢``, the
    fullwidth ``１``) and ``_`` between digits (``1_000``); a number typed to apf-mj (an
    option's value, ``--set``'s, a world's robot or mover text) is ASCII: digits, a sign, a
    point, an exponent. Each place that reads one passes its text through here first.
    """
    if _plain(text):
        return text
    raise ValueError(f"{text!r}: {PLAIN}")


def shown_number(value: object) -> str:
    """``value`` quoted for an error that it is no number; with why, if it is not plain."""
    plain = not isinstance(value, str) or _plain(value)
    return repr(value) if plain else f"{value!r} ({PLAIN})"


def is_number(value: object) -> bool:
    """Whether ``value`` is a real number (a NumPy one too), not a bool, str or None."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def short(value: object) -> str:
    """``value`` as an error shows it: a whole number of over 24 digits as ``1e400``."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        power = len(str(abs(int(value)))) - 1
        if power >= 24:  # not in 401 digits
            return f"{int(value) // 10 ** power}e{power}"
    return repr(value)


def fits_float(value: object) -> bool:
    """Whether ``value`` is a number (:func:`is_number`) that a float holds: 10**400 is not."""
    if not is_number(value):
        return False
    try:
        float(value)  # type: ignore[arg-type]
    except OverflowError:
        return False
    return True


def check_float(value: object, label: str, name: str) -> None:
    """Refuse a ``value`` that is no number, or one no float holds, naming ``label``.

    Raises:
        ParameterError: ``pose x must be a number, got 'a'``, or ``... a number a float can
            hold, got 1e400`` (an integer beyond 1.8e308, which ``math`` cannot take).
    """
    if not fits_float(value):
        holds = " a float can hold" if is_number(value) else ""
        raise ParameterError(f"{label} must be a number{holds}, got {short(value)}", name)


def check_length(value: object, label: str) -> None:
    """Refuse a ``value`` that is not a finite number > 0, naming ``label`` (a length [m]).

    Raises:
        ParameterError: ``radius must be a finite number > 0 [m], got nan``.
    """
    if not fits_float(value) or not (math.isfinite(value) and value > 0):  # type: ignore[arg-type, operator]
        raise ParameterError(f"{label} must be a finite number > 0 [m], got {short(value)}")


def check_count(value: object, label: str, none_ok: bool = False) -> None:
    """Refuse a ``value`` that is not a whole number >= 1 (or None, if ``none_ok``).

    Raises:
        ParameterError: Naming ``label``: ``threads must be a whole number >= 1, got '2'``.
    """
    if none_ok and value is None:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ParameterError(f"{label} must be a whole number >= 1{' or None' if none_ok else ''}"
                             f", got {value!r}")


WHOLE_LIMIT = 2**63
"""Whole-number parameters lie in ``[-WHOLE_LIMIT, WHOLE_LIMIT)``: 64-bit integers."""


def check_numbers(instance: Any, non_negative: Iterable[str] = (), label: str = "parameter",
                  only: Iterable[str] | None = None) -> None:
    """Every field must be a finite number, > 0 unless named in ``non_negative`` (>= 0).

    A real number of another type (NumPy's ``float32`` or ``int64``, a ``Fraction``) is stored
    as Python's ``float`` or ``int`` instead: what is written of the parameters stays JSON.

    Args:
        instance: A dataclass instance.
        non_negative: Fields allowed to be zero.
        label: Word the message starts with, e.g. ``parameter``.
        only: Check just these fields (default: all).

    Raises:
        ParameterError: Naming the field and what is wrong with its value.
    """
    zero_ok = set(non_negative)
    names = list(only) if only is not None else [f.name for f in dataclasses.fields(instance)]
    for name in names:
        value = getattr(instance, name)
        if not is_number(value):
            raise ParameterError(f"{label} {name} must be a number, got {value!r}", name)
        if type(value) not in (int, float):  # NumPy's float32 or int64, a Fraction: as Python's
            value = int(value) if isinstance(value, numbers.Integral) else float(value)
            object.__setattr__(instance, name, value)  # a frozen dataclass's __post_init__
        if isinstance(value, int) and not -WHOLE_LIMIT <= value < WHOLE_LIMIT:
            # The compiled kernels take whole numbers as 64-bit ones; a float has no room.
            raise ParameterError(f"{label} {name} must be within +-2**63 ({WHOLE_LIMIT:.3g}), "
                                 f"got {short(value)}", name)
        if not math.isfinite(value):
            raise ParameterError(f"{label} {name} must be finite, got {value}", name)
        if name in zero_ok:
            if value < 0:
                raise ParameterError(f"{label} {name} must be >= 0, got {value}", name)
        elif value <= 0:
            raise ParameterError(f"{label} {name} must be > 0, got {value}", name)
