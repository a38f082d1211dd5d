"""The command line's argument parser: its complaints raised as errors, each option given once.

argparse keeps the last of an option given twice (``--profile barn --profile none`` ran with
no profile, without a word). Here an option that takes one value, given twice with two values,
is refused in one line, as ``--set`` of one parameter to two values is; given twice with one
value it is taken. An option that adds to a list (``--set``, ``--suite``) is repeatable.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from apf_mj.errors import InputError

GIVEN = "given"
"""The attribute of the parsed arguments that holds the value of each option given, by its
``dest``: what :func:`given` reads."""

ONCE_NOTE = ("An option that takes one value is given once: given twice with two values, it is "
             "refused.")
"""What ``--help`` says of an option given twice."""


class UsageError(InputError):
    """A command-line option that argparse rejected."""


def _shown(value: object) -> str | None:
    """A value an option was given, as the user typed it (near enough); None if not plain."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):  # a pose, a selection
        value = dataclasses.astuple(value)
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (str, Path, int)):
        return str(value)
    if isinstance(value, (tuple, list)):  # a pose, or a type that splits at commas (--methods)
        items = [_shown(v) for v in value]
        return None if None in items else ",".join(str(i) for i in items)
    return None


class GivenOnce(argparse._StoreAction):
    """argparse's ``store``, which refuses a second, different value of its option."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: str | Sequence[Any] | None, option_string: str | None = None) -> None:
        """Store ``values``, unless the option was given before with other values."""
        given = vars(namespace).setdefault(GIVEN, {})
        if self.dest in given and given[self.dest] != values:
            name = option_string or self.metavar or self.dest
            shown = (_shown(given[self.dest]), _shown(values))
            both = f", as {shown[0]} and {shown[1]}" if None not in shown else ""
            raise UsageError(f"{name}: given twice{both}; give it once")
        given[self.dest] = values
        super().__call__(parser, namespace, values, option_string)


class Parser(argparse.ArgumentParser):
    """An argument parser that raises :class:`UsageError` instead of exiting.

    Its options of one value (argparse's ``store``, the default action) are :class:`GivenOnce`;
    so are those of the commands added to it with ``add_subparsers``.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.register("action", None, GivenOnce)
        self.register("action", "store", GivenOnce)

    def error(self, message: str) -> None:  # type: ignore[override]
        """Raise the parser's complaint as a :class:`UsageError`."""
        raise UsageError(message)


def given(args: argparse.Namespace, dest: str) -> bool:
    """Whether the option of ``dest`` (one of one value) was given on the command line."""
    return dest in getattr(args, GIVEN, {})
