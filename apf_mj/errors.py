"""Exceptions raised by apf_mj.

Every error a user can cause (a bad file, option or parameter) is an :class:`InputError`; the
command line turns it into one line on stderr and exit code 2.
"""

import difflib
from collections.abc import Iterable, Sequence
from typing import TypeVar

T = TypeVar("T")


def closest(name: object, known: Iterable[str]) -> str | None:
    """The one of ``known`` that ``name`` was likely meant as (a typo, another case), or None.

    ``etaa`` and ``ETA`` are ``eta``; a name like none of them is None.
    """
    by_lower = {k.lower(): k for k in known}
    found = difflib.get_close_matches(str(name).strip().lower(), list(by_lower), n=1)
    return by_lower[found[0]] if found else None


def did_you_mean(name: object, known: Iterable[str], aside: bool = False) -> str:
    """The end of an error about an unknown ``name``: the :func:`closest` of ``known``, or "".

    ``; did you mean 'eta'?``, or `` (did you mean 'eta'?)`` if ``aside`` (a message that goes
    on after it, with the known names). A ``name`` with a ``/`` in it is a path, not a name:
    no name is suggested for it.
    """
    close = closest(name, known) if "/" not in str(name) else None
    if close is None:
        return ""
    return f" (did you mean {close!r}?)" if aside else f"; did you mean {close!r}?"


def given_twice(items: Sequence[T]) -> T | None:
    """The first of ``items`` that one before it equals, or None: the one an error names.

    A list of names (methods, cameras) that names one twice is refused, not collapsed.
    """
    return next((item for i, item in enumerate(items) if item in items[:i]), None)


def one_line(text: str) -> str:
    r"""``text`` as one line of an error, each character that is not printable escaped.

    A line break or another control character in it (one a path or a name was given with)
    is written as Python writes it in a string: ``\n``, ``\x1b``, ``\u2028``.
    """
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def counted(count: int | None, noun: str) -> str:
    """``count`` of ``noun`` in words: ``1 chunk``, ``2 chunks``, ``0 chunks``, ``2 boxes``.

    None is ``an unknown number of chunks``. What apf-mj says of a count of things goes
    through here, so that one is never ``1 chunks``.
    """
    many = noun + ("es" if noun.endswith(("s", "x", "ch", "sh")) else "s")  # boxes
    if count is None:
        return f"an unknown number of {many}"
    return f"{count} {noun if count == 1 else many}"


class ApfMjError(Exception):
    """Base class of every error apf_mj raises on purpose."""


class InputError(ApfMjError):
    """Bad input: a file, option or parameter that cannot be used as given."""


class ModelError(InputError):
    """A world or robot file that does not load, or lacks a part apf_mj needs."""


class PlacementError(ModelError):
    """A start or goal that lies inside an obstacle, or a robot that collides at its start.

    Attributes:
        which: ``start`` or ``goal``.
        given: Whether the pose was given by the caller (not read from the world's sites).
    """

    def __init__(self, message: str, which: str, given: bool) -> None:
        super().__init__(message)
        self.which = which
        self.given = given


class MissingPoseError(ModelError):
    """A world with no ``start`` or ``goal`` site, where none was given instead.

    Attributes:
        which: ``start`` or ``goal``.
    """

    def __init__(self, message: str, which: str) -> None:
        super().__init__(message)
        self.which = which


class ParameterError(InputError):
    """A parameter that is unknown, not a number, not finite or out of its range.

    Attributes:
        parameter: The parameter's name (a dataclass field), when one parameter is at fault.
    """

    def __init__(self, message: str, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter


def check_kind(value: object, kind: type | tuple[type, ...], label: str,
               none_ok: bool = False) -> None:
    """Refuse a ``value`` that is not of ``kind`` (or None, if ``none_ok``), naming ``label``.

    For the Python API's arguments that no number check can take (a params dataclass, a
    path): ``params must be RandomWorldParams, not dict``; ``outline must be Outline or None,
    not str``.

    Raises:
        ParameterError: It is not.
    """
    if not isinstance(value, kind) and not (none_ok and value is None):
        kinds = kind if isinstance(kind, tuple) else (kind,)
        names = " or ".join([k.__name__ for k in kinds] + (["None"] if none_ok else []))
        raise ParameterError(f"{label} must be {names}, not {type(value).__name__}")
