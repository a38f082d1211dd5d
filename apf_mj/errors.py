"""Exceptions raised by apf_mj.

Every error a user can cause (a bad file, option or parameter) is an :class:`InputError`; the
command line turns it into one line on stderr and exit code 2.
"""


class ApfMjError(Exception):
    """Base class of every error apf_mj raises on purpose."""


class InputError(ApfMjError):
    """Bad input: a file, option or parameter that cannot be used as given."""


class ModelError(InputError):
    """A world or robot file that does not load, or lacks a part apf_mj needs."""


class ParameterError(InputError):
    """A parameter that is unknown, not a number, not finite or out of its range."""
