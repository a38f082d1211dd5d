"""apf-mj: artificial-potential-field navigation of a differential-drive robot in MuJoCo.

The data path, one subpackage per stage:

- :mod:`apf_mj.nav`: the maths, pure NumPy (perception, fields, drive, controller, escape).
- :mod:`apf_mj.model`: the robot and worlds as MuJoCo models (MJCF, SDF, generators).
- :mod:`apf_mj.sim`: sensing and the loop that closes it through ``mj_step``.
- :mod:`apf_mj.record`: Foxglove topics, MCAP files and the live view.
- :mod:`apf_mj.bench`: suites, sweeps, performance, scoring and reports.
- :mod:`apf_mj.cli`: the ``apf-mj`` command.
"""

from apf_mj._version import __version__
from apf_mj.api import run_bench, scenario, simulate, simulate_batch
from apf_mj.errors import ApfMjError, InputError, ModelError, ParameterError, PlacementError
from apf_mj.model.world import Pose2D, Scenario, load_scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.drive import DiffDrive, HeadingParams, Twist, WheelSpeeds
from apf_mj.nav.escape import EscapeController, EscapeParams
from apf_mj.nav.fields import FIELDS, ApfParams, Field, classic_field, modified_field
from apf_mj.nav.methods import METHOD_NAMES, Settings, make_controller
from apf_mj.nav.perception import GroupingParams
from apf_mj.sim.loop import Outcome, RunConfig, Status, run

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
