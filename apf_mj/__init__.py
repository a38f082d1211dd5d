"""apf-mj: artificial-potential-field navigation of a differential-drive robot in MuJoCo.

The data path, one subpackage per stage:

- :mod:`apf_mj.nav`: the maths, pure NumPy (perception, fields, drive, controller, escape).
- :mod:`apf_mj.model`: the robot and worlds as MuJoCo models (MJCF, SDF, generators).
- :mod:`apf_mj.sim`: sensing and the loop that closes it through ``mj_step``.
- :mod:`apf_mj.record`: Foxglove topics, MCAP files and the live view.
- :mod:`apf_mj.bench`: suites, sweeps, performance, scoring and reports.
- :mod:`apf_mj.cli`: the ``apf-mj`` command.
"""

from typing import TYPE_CHECKING

from apf_mj._version import __version__
from apf_mj.errors import ApfMjError, InputError, ModelError, ParameterError, PlacementError

if TYPE_CHECKING:
    from apf_mj.api import run_bench, scenario, simulate, simulate_batch
    from apf_mj.model.world import Pose2D, Scenario, load_scenario
    from apf_mj.nav.controller import Controller
    from apf_mj.nav.drive import DiffDrive, HeadingParams, Twist, WheelSpeeds
    from apf_mj.nav.escape import EscapeController
    from apf_mj.nav.escape_params import EscapeParams
    from apf_mj.nav.fields import FIELDS, ApfParams, Field, classic_field, modified_field
    from apf_mj.nav.methods import METHOD_NAMES, Settings, make_controller
    from apf_mj.nav.perception import GroupingParams
    from apf_mj.sim.config import RunConfig
    from apf_mj.sim.loop import run
    from apf_mj.sim.outcome import Outcome, Status

_LAZY = {
    "run_bench": "apf_mj.api",
    "scenario": "apf_mj.api",
    "simulate": "apf_mj.api",
    "simulate_batch": "apf_mj.api",
    "Pose2D": "apf_mj.model.world",
    "Scenario": "apf_mj.model.world",
    "load_scenario": "apf_mj.model.world",
    "Controller": "apf_mj.nav.controller",
    "DiffDrive": "apf_mj.nav.drive",
    "HeadingParams": "apf_mj.nav.drive",
    "Twist": "apf_mj.nav.drive",
    "WheelSpeeds": "apf_mj.nav.drive",
    "EscapeController": "apf_mj.nav.escape",
    "EscapeParams": "apf_mj.nav.escape_params",
    "FIELDS": "apf_mj.nav.fields",
    "ApfParams": "apf_mj.nav.fields",
    "Field": "apf_mj.nav.fields",
    "classic_field": "apf_mj.nav.fields",
    "modified_field": "apf_mj.nav.fields",
    "METHOD_NAMES": "apf_mj.nav.methods",
    "Settings": "apf_mj.nav.methods",
    "make_controller": "apf_mj.nav.methods",
    "GroupingParams": "apf_mj.nav.perception",
    "Outcome": "apf_mj.sim.loop",
    "RunConfig": "apf_mj.sim.loop",
    "Status": "apf_mj.sim.loop",
    "run": "apf_mj.sim.loop",
}
"""Where each name of the package root lives; imported on first use, so that the command
line can handle signals before MuJoCo and NumPy load."""

__all__ = [
    "FIELDS",
    "METHOD_NAMES",
    "ApfMjError",
    "ApfParams",
    "Controller",
    "DiffDrive",
    "EscapeController",
    "EscapeParams",
    "Field",
    "GroupingParams",
    "HeadingParams",
    "InputError",
    "ModelError",
    "Outcome",
    "ParameterError",
    "PlacementError",
    "Pose2D",
    "RunConfig",
    "Scenario",
    "Settings",
    "Status",
    "Twist",
    "WheelSpeeds",
    "__version__",
    "classic_field",
    "load_scenario",
    "make_controller",
    "modified_field",
    "run",
    "run_bench",
    "scenario",
    "simulate",
    "simulate_batch",
]


def __getattr__(name: str) -> object:
    """A name of :data:`__all__`, imported from its module on first use."""
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'apf_mj' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The names of :data:`__all__` with the rest of the module's: the lazy ones are listed too."""
    return sorted(set(globals()) | set(__all__))
