"""Parameters by name: overrides onto frozen dataclasses, and the number checks."""

from __future__ import annotations

import math
from dataclasses import FrozenInstanceError, dataclass

import pytest

from apf_mj.errors import ParameterError
from apf_mj.nav.params import check_numbers, field_names, override


@dataclass(frozen=True)
class Gains:
    gain: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        check_numbers(self, non_negative=("offset",), label="gain")


@dataclass(frozen=True)
class Counts:
    count: int = 3
    scale: float = 2.0

    def __post_init__(self) -> None:
        check_numbers(self)


def test_field_names_in_declaration_order():
    assert field_names(Gains()) == ("gain", "offset")
    assert field_names(Counts()) == ("count", "scale")


def test_override_routes_each_name_to_its_owner_and_parses_strings():
    gains, counts = Gains(), Counts()
    new_gains, new_counts = override([gains, counts], {"offset": "0.5", "count": "7"})
    assert new_gains == Gains(1.0, 0.5)
    assert new_counts == Counts(7, 2.0)
    assert type(new_counts.count) is int
    assert gains == Gains()  # the originals are untouched


def test_override_returns_untouched_instances_themselves():
    gains, counts = Gains(), Counts()
    result = override([gains, counts], {"scale": 3})
    assert result[0] is gains
    assert result[1] == Counts(3, 3.0) and type(result[1].scale) is float
    assert override([gains, counts], {}) == [gains, counts]


def test_unknown_name_lists_every_known_one_in_order():
    with pytest.raises(ParameterError) as caught:
        override([Gains(), Counts()], {"gian": "1"})
    assert str(caught.value) == ("unknown parameter 'gian' (did you mean 'gain'?); known: gain, "
                                 "offset, count, scale")


@pytest.mark.parametrize("name, raw, message", [
    ("gain", "high", "parameter gain must be a number, got 'high'"),
    ("gain", None, "parameter gain must be a number, got None"),
    ("count", "2.5", "parameter count must be a whole number, got '2.5'"),
    ("count", "many", "parameter count must be a whole number, got 'many'"),
])
def test_values_that_are_not_numbers_are_refused(name, raw, message):
    with pytest.raises(ParameterError) as caught:
        override([Gains(), Counts()], {name: raw})
    assert str(caught.value) == message


@pytest.mark.parametrize("name, raw, message", [
    ("gain", "0", "gain gain must be > 0, got 0.0"),
    ("gain", "-inf", "gain gain must be finite, got -inf"),
    ("offset", "-0.1", "gain offset must be >= 0, got -0.1"),
    ("count", "0", "parameter count must be > 0, got 0"),
])
def test_the_dataclass_checks_the_result(name, raw, message):
    with pytest.raises(ParameterError) as caught:
        override([Gains(), Counts()], {name: raw})
    assert str(caught.value) == message


def test_zero_is_allowed_only_where_named():
    (gains,) = override([Gains()], {"offset": "0"})
    assert gains.offset == 0.0
    with pytest.raises(ParameterError, match="gain must be > 0"):
        Gains(gain=0.0)


def test_a_float_that_is_not_whole_is_refused_for_a_whole_number():
    with pytest.raises(ParameterError, match="count must be a whole number"):
        override([Counts()], {"count": 2.5})


@pytest.mark.parametrize("value, message", [
    (True, "must be a number, got True"),
    ("1", "must be a number, got '1'"),
    (None, "must be a number, got None"),
    (math.nan, "must be finite, got nan"),
    (math.inf, "must be finite, got inf"),
    (0, "must be > 0, got 0"),
    (-1.5, "must be > 0, got -1.5"),
])
def test_check_numbers_messages(value, message):
    @dataclass
    class One:
        x: object

    with pytest.raises(ParameterError) as caught:
        check_numbers(One(value), label="drive")
    assert str(caught.value) == f"drive x {message}"


def test_check_numbers_bounds():
    @dataclass
    class Two:
        a: float
        b: float

    check_numbers(Two(1e-300, 0.0), non_negative=("b",))  # just above zero, and zero
    check_numbers(Two(3, 4))  # whole numbers are numbers
    with pytest.raises(ParameterError, match="parameter b must be >= 0, got -1e-300"):
        check_numbers(Two(1.0, -1e-300), non_negative=("b",))


def test_check_numbers_only_checks_the_named_fields():
    @dataclass
    class Two:
        a: float
        b: object

    check_numbers(Two(1.0, "not checked"), only=("a",))
    with pytest.raises(ParameterError, match="parameter b must be a number"):
        check_numbers(Two(1.0, "checked"))
    with pytest.raises(ParameterError, match="parameter a must be > 0"):
        check_numbers(Two(0.0, 1.0), only=["a"])


def test_overridden_instances_stay_frozen():
    (gains,) = override([Gains()], {"gain": 2})
    with pytest.raises(FrozenInstanceError):
        gains.gain = 3.0
