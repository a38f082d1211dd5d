"""The noise of :mod:`apf_mj.nav.noise` put on a run's rangefinder readings in MuJoCo.

The noisy readings replace the exact ones in ``data.sensordata``, once per control period
after the physics step, so that everything downstream (the controller, the recording, the
live view) sees the scan the robot saw. With an angular jitter, the jittered rays are cast
again (``mj_ray``, ignoring the body each sensor's site is on, as a rangefinder does).
"""

from __future__ import annotations

import mujoco
import numpy as np

from apf_mj.model.robot import Robot
from apf_mj.nav.noise import NoiseParams, jitter, noisy_ranges
from apf_mj.sim.sensing import ranges_of


class ScanNoise:
    """One run's scan noise, with its own generator; :meth:`apply` after each period."""

    def __init__(self, model: mujoco.MjModel, robot: Robot, params: NoiseParams) -> None:
        """Noise ``params`` on ``robot``'s rangefinders in ``model``; names looked up once."""
        self.params = params
        self._model = model
        self._rng = params.generator()
        self._adr = robot.ray_adr
        self._sites = robot.ray_sites
        self._cutoff = robot.ray_cutoff
        self._exclude = [int(b) for b in model.site_bodyid[robot.ray_sites]]
        self._geom = np.zeros(1, dtype=np.int32)

    def apply(self, data: mujoco.MjData) -> None:
        """Replace the exact readings in ``data.sensordata`` by noisy ones."""
        if self.params.angle_noise:
            exact = self._cast(data)
        else:
            exact = ranges_of(data.sensordata[self._adr], self._cutoff)
        noisy = noisy_ranges(exact, self._cutoff, self.params, self._rng)
        data.sensordata[self._adr] = np.where(np.isfinite(noisy), noisy, -1.0)

    def _cast(self, data: mujoco.MjData) -> np.ndarray:
        """Ranges (N,) [m] of the rays cast at jittered bearings, ``inf`` for no hit."""
        origins = data.site_xpos[self._sites]
        axes = data.site_xmat[self._sites][:, [2, 5, 8]]
        directions = jitter(axes, self.params, self._rng)
        out = np.empty(len(self._sites))
        for i in range(len(self._sites)):
            out[i] = mujoco.mj_ray(self._model, data, origins[i], directions[i], None, 1,
                                   self._exclude[i], self._geom)
        return ranges_of(out, self._cutoff)
