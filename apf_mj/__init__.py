"""apf-mj: artificial-potential-field navigation of a differential-drive robot in MuJoCo.

The maths (:mod:`apf_mj.fields`, :mod:`apf_mj.drive`, :mod:`apf_mj.perception`) is pure NumPy;
MuJoCo enters in :mod:`apf_mj.robot`, :mod:`apf_mj.world`, :mod:`apf_mj.sensing` and the run
loop :mod:`apf_mj.sim`; the command line is :mod:`apf_mj.cli`.
"""

__version__ = "0.1.0"

from apf_mj.controller import METHODS, Controller
from apf_mj.drive import DiffDrive, HeadingParams, Twist, WheelSpeeds
from apf_mj.errors import ApfMjError, InputError, ModelError, ParameterError
from apf_mj.escape import EscapeController, EscapeParams
from apf_mj.fields import ApfParams, Field, classic_field, modified_field
from apf_mj.methods import METHOD_NAMES, make_controller
from apf_mj.perception import GroupingParams
from apf_mj.sim import Outcome, RunConfig, Status, run
from apf_mj.world import Pose2D, Scenario, load_scenario

__all__ = [
    "METHODS",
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
    "Pose2D",
    "RunConfig",
    "Scenario",
    "Status",
    "Twist",
    "WheelSpeeds",
    "__version__",
    "classic_field",
    "load_scenario",
    "make_controller",
    "modified_field",
    "run",
]
