"""Parameters of many runs, one row per run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from apf_mj.nav.drive import DiffDrive, DriveStack
from apf_mj.nav.stacking import runs, stack, stack_one, stack_type, take


@dataclass(frozen=True)
class Knobs:
    a: float = 1.0
    n: int = 2
    on: int = 1


KNOBS = stack_type(Knobs)
ITEMS = [Knobs(1.5, 3, 0), Knobs(), Knobs(-2.0, 7, 1)]


def test_stack_holds_each_field_as_a_float_in_run_order():
    s = stack(ITEMS)
    assert runs(s) == 3 and s.dtype == KNOBS and s.dtype.names == ("a", "n", "on")
    np.testing.assert_array_equal(s["a"], [1.5, 1.0, -2.0])
    np.testing.assert_array_equal(s["n"], [3.0, 2.0, 7.0])
    np.testing.assert_array_equal(s["on"], [0.0, 1.0, 1.0])
    assert s["a"].dtype == float and s["n"].dtype == float
    assert s[2]["n"] == 7.0  # a run's row, read by name


def test_stacks_are_read_only():
    s = stack(ITEMS)
    with pytest.raises(ValueError, match="read-only"):
        s["a"][0] = 9.0


def test_take_picks_runs_by_index_in_the_order_given():
    s = take(stack(ITEMS), np.array([2, 0, 2]))
    assert runs(s) == 3
    np.testing.assert_array_equal(s["a"], [-2.0, 1.5, -2.0])
    np.testing.assert_array_equal(s["n"], [7.0, 3.0, 7.0])
    with pytest.raises(ValueError, match="read-only"):
        s["a"][0] = 0.0
    empty = take(stack(ITEMS), np.array([], dtype=np.intp))
    assert runs(empty) == 0


def test_an_unknown_field_is_an_error_naming_it():
    with pytest.raises(ValueError, match="no field of name b"):
        stack(ITEMS)["b"]  # noqa: B018
    assert "wheel_radius" not in stack(ITEMS).dtype.names


def test_stack_of_nothing_is_refused():
    with pytest.raises(ValueError, match="at least one item"):
        stack([])


def test_stack_one_is_a_one_run_stack_and_cached_per_value():
    drive = DiffDrive(0.05, 0.3, 20.0, 40.0)
    one = stack_one(drive)
    assert runs(one) == 1 and one.dtype == DriveStack
    assert tuple(one[0]) == (0.05, 0.3, 20.0, 40.0)
    # Equal frozen parameters share one stack; different ones do not.
    assert stack_one(DiffDrive(0.05, 0.3, 20.0, 40.0)) is one
    other = stack_one(DiffDrive(0.05, 0.3, 10.0, 40.0))
    assert other is not one and other["max_wheel_speed"][0] == 10.0
