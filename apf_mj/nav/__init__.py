"""Navigation: sensed points -> potential field -> twist -> wheel speeds, with no MuJoCo.

The rule of this subpackage: it imports nothing of apf_mj but itself and :mod:`apf_mj.errors`,
and nothing of MuJoCo (a test enforces it). Modules, along the data path:

- :mod:`~apf_mj.nav.perception`: ray hits -> obstacle groups -> nearest point per group.
- :mod:`~apf_mj.nav.fields`: the classic and the modified (paper) potential fields.
- :mod:`~apf_mj.nav.drive`: force -> twist -> wheel speeds within the limits.
- :mod:`~apf_mj.nav.safety`: the safety layer under every method's twist.
- :mod:`~apf_mj.nav.controller`: one controller update, perception to wheels.
- :mod:`~apf_mj.nav.mapping`, :mod:`~apf_mj.nav.progress`, :mod:`~apf_mj.nav.escape`,
  :mod:`~apf_mj.nav.escape_step`: the ``escape`` navigator's map, stuck detection, planner
  and its update while it follows a plan. The map's kernels lie beside it:
  :mod:`~apf_mj.nav.grid_cells` (its cells), :mod:`~apf_mj.nav.grid_scan` (a scan into it),
  :mod:`~apf_mj.nav.grid_walks` (walks on it), :mod:`~apf_mj.nav.grid_plan` (its navigation
  function) and :mod:`~apf_mj.nav.marching` (the fast march).
- :mod:`~apf_mj.nav.methods`: methods by name and the settings they take.
- :mod:`~apf_mj.nav.params`, :mod:`~apf_mj.nav.stacking`: parameter checks and per-run stacks.
- :mod:`~apf_mj.nav.jit`: how the kernels, beside their concepts above, are compiled with
  numba, cached and loaded; ``NUMBA_DISABLE_JIT=1`` runs them as Python.
"""

from apf_mj.nav.controller import Command, Controller
from apf_mj.nav.drive import DiffDrive, HeadingParams, Twist, WheelSpeeds
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.fields import ApfParams, Field, classic_field, modified_field
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.methods import METHOD_NAMES, BodyParams, Settings, controller_for, make_controller
from apf_mj.nav.perception import GroupingParams, Outline, Percept
from apf_mj.nav.progress import MotionMonitor, ProgressMonitor, StuckDetector
from apf_mj.nav.safety import SafetyParams, safe_twists

__all__ = [
    "METHOD_NAMES",
    "ApfParams",
    "BodyParams",
    "Command",
    "Controller",
    "DiffDrive",
    "EscapeController",
    "EscapeParams",
    "Field",
    "GroupingParams",
    "HeadingParams",
    "MotionMonitor",
    "OccupancyGrid",
    "Outline",
    "Percept",
    "ProgressMonitor",
    "SafetyParams",
    "Settings",
    "StuckDetector",
    "Twist",
    "WheelSpeeds",
    "classic_field",
    "controller_for",
    "make_controller",
    "modified_field",
    "safe_twists",
]
