"""Navigation methods by name: their settings and the controllers they build."""

from __future__ import annotations

import dataclasses

import pytest

from apf_mj.errors import ParameterError
from apf_mj.nav.controller import Controller
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.fields import FIELDS
from apf_mj.nav.methods import (
    METHOD_NAMES,
    BodyParams,
    Settings,
    controller_for,
    make_controller,
)
from apf_mj.nav.perception import Outline

DRIVE = DiffDrive(0.05, 0.3, 20.0, 40.0)


def test_method_names_are_the_fields_and_escape():
    assert METHOD_NAMES == (*FIELDS, "escape")
    assert set(METHOD_NAMES) == {"classic", "modified", "escape"}


def test_values_name_every_setting_once_and_round_trip():
    settings = Settings()
    values = settings.values()
    groups = settings.groups().values()
    assert len(values) == sum(len(dataclasses.fields(g)) for g in groups)
    assert Settings().with_values(values).values() == values
    changed = settings.with_values({"eta": "1.5", "cruise_speed": 0.4, "circle_fraction": 1.0,
                                    "safety": "0", "carve": "3"})
    # What a bench hands each run: the values given, which are given again there.
    assert Settings().with_values(changed.overrides()) == changed
    assert changed.given == {"eta", "cruise_speed", "circle_fraction", "safety", "carve"}
    assert changed.values() == {**values, "eta": 1.5, "cruise_speed": 0.4,
                                "circle_fraction": 1.0, "safety": 0, "carve": 3}


def test_with_values_changes_only_the_named_settings_and_keeps_the_original():
    base = Settings()
    changed = base.with_values({"rho0": 0.8, "stuck_window": "7"})
    assert (changed.apf.rho0, changed.escape.stuck_window) == (0.8, 7.0)
    assert changed.heading == base.heading and changed.safety == base.safety
    assert base.apf.rho0 == 0.5  # frozen: the original is untouched
    assert base.with_values({}) == base


def test_whole_number_settings_stay_whole():
    changed = Settings().with_values({"safety": "0", "carve": "2"})
    assert type(changed.safety.safety) is int and type(changed.escape.carve) is int
    with pytest.raises(ParameterError, match="carve must be a whole number, got '2.5'"):
        Settings().with_values({"carve": "2.5"})


def test_unknown_setting_lists_the_known_ones():
    with pytest.raises(ParameterError, match="unknown parameter 'gain'") as caught:
        Settings().with_values({"gain": 1.0})
    message = str(caught.value)
    for name in Settings().values():
        assert name in message


@pytest.mark.parametrize("values, message", [
    ({"eta": "-1"}, "eta must be > 0"),
    ({"circle_fraction": "1.5"}, "circle_fraction must be from 0 to 1, got 1.5"),
    ({"safety": "2"}, "safety must be 0 or 1"),
    ({"cruise_speed": "fast"}, "cruise_speed must be a number"),
])
def test_with_values_refuses_what_the_groups_refuse(values, message):
    with pytest.raises(ParameterError, match=message):
        Settings().with_values(values)


@pytest.mark.parametrize("fraction", [-0.01, 1.01, float("nan"), float("inf")])
def test_body_circle_fraction_must_be_from_0_to_1(fraction):
    with pytest.raises(ParameterError, match="circle_fraction must be from 0 to 1"):
        BodyParams(fraction)


def test_body_radius_runs_from_the_half_width_to_the_circumscribed_circle():
    assert BodyParams(0.0).radius(0.3, 0.2) == pytest.approx(0.2)
    assert BodyParams(1.0).radius(0.3, 0.2) == pytest.approx(0.3)
    assert BodyParams(0.5).radius(0.3, 0.2) == pytest.approx(0.25)


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_make_controller_builds_each_method_with_the_grown_radius(method):
    settings = Settings().with_values({"circle_fraction": 0.5, "eta": 1.25,
                                       "cruise_speed": 0.4, "safety_margin": 0.06})
    controller = make_controller(method, DRIVE, 0.3, 0.2, settings)
    expected = EscapeController if method == "escape" else Controller
    assert type(controller) is expected
    assert controller.method == method
    assert controller.radius == pytest.approx(0.25)
    assert controller.params == settings.apf
    assert controller.heading == settings.heading
    assert controller.safety == settings.safety
    assert controller.drive is DRIVE
    # No outline given: a circle of the grown radius.
    assert controller.outline == Outline.circle(0.25)
    if method == "escape":
        assert controller.escape == settings.escape


def test_make_controller_defaults_half_width_to_the_radius_and_keeps_an_outline():
    outline = Outline(0.3, 0.2, True)
    controller = make_controller("modified", DRIVE, 0.3, settings=Settings(body=BodyParams(0.0)),
                                 outline=outline)
    assert controller.radius == pytest.approx(0.3)  # half width = radius: nothing to shrink
    assert controller.outline == outline
    assert make_controller("classic", DRIVE, 0.3).params == Settings().apf


def test_controller_for_takes_the_robots_body():
    class Body:
        drive = DRIVE
        radius = 0.3
        half_width = 0.1
        outline = Outline(0.25, 0.1, True)
        max_yaw_rate = float("inf")

    controller = controller_for(Body(), "escape", Settings(body=BodyParams(0.0)))
    assert isinstance(controller, EscapeController)
    assert controller.radius == pytest.approx(0.1)
    assert controller.outline == Body.outline


def test_unknown_method_lists_every_method():
    with pytest.raises(ParameterError, match="unknown method 'bug'; known: classic, modified, "
                                             "escape"):
        make_controller("bug", DRIVE, 0.2)


def test_the_robots_own_yaw_limit_caps_the_heading_control():
    from types import SimpleNamespace

    from apf_mj.nav.drive import DiffDrive, HeadingParams
    from apf_mj.nav.methods import controller_for
    from apf_mj.nav.perception import Outline

    drive = DiffDrive(0.1, 0.4, 10.0, 20.0)
    body = SimpleNamespace(drive=drive, radius=0.3, half_width=0.2,
                           outline=Outline.circle(0.3), max_yaw_rate=1.5)
    assert controller_for(body, "modified").heading.max_yaw_rate == 1.5
    loose = Settings(heading=HeadingParams(max_yaw_rate=1.0))
    assert controller_for(body, "escape", loose).heading.max_yaw_rate == 1.0
    body.max_yaw_rate = float("inf")
    assert controller_for(body, "classic").heading.max_yaw_rate == HeadingParams().max_yaw_rate
