"""A rangefinder's noise: Gaussian range error, angular jitter, dropouts and spurious returns.

Real rangefinders are not exact. The model here puts on an exact scan what IR-SIM's and most
simulators' lidar models do:

- each range is off by a Gaussian error of ``range_noise`` [m];
- each ray is cast at its bearing plus a Gaussian jitter of ``angle_noise`` [rad], while the
  robot takes the reading as being at the nominal bearing (the simulation casts the jittered
  ray; :func:`jitter` gives its directions);
- with probability ``dropout`` a ray returns nothing (as a dark or glancing surface does);
- with probability ``spurious`` a ray returns a short range, uniform between
  :data:`SPURIOUS_NEAREST` and what it would have read (dust, a reflection).

Every draw comes from one generator seeded with ``noise_seed``, so a noisy run is as
deterministic as an exact one. Everything off (the default) leaves the scan exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav.params import check_numbers

SPURIOUS_NEAREST = 0.05
"""The shortest spurious return [m]."""


@dataclass(frozen=True)
class NoiseParams:
    """Noise on the rangefinders' readings; all zero (the default) is an exact scan.

    Attributes:
        range_noise: Standard deviation of each range's Gaussian error [m].
        angle_noise: Standard deviation of each ray's bearing jitter [rad].
        dropout: Probability that a ray returns nothing [-].
        spurious: Probability that a ray returns a short, false range [-].
        noise_seed: Seed of the draws; the same seed gives the same noise [-].
    """

    range_noise: float = 0.0
    angle_noise: float = 0.0
    dropout: float = 0.0
    spurious: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        check_numbers(self, non_negative=("range_noise", "angle_noise", "dropout", "spurious",
                                          "noise_seed"))
        if not float(self.noise_seed).is_integer():  # a seed of 1.5 would be taken as 1
            raise ParameterError(
                f"parameter noise_seed must be a whole number, got {self.noise_seed}")
        if self.angle_noise > 0.5:
            raise ParameterError(
                f"parameter angle_noise must be at most 0.5 rad, got {self.angle_noise}")
        if self.dropout + self.spurious > 1.0:
            raise ParameterError(
                "parameters dropout and spurious are probabilities of one ray and must sum to "
                f"at most 1, got {self.dropout} + {self.spurious}")

    @property
    def exact(self) -> bool:
        """Whether the scan stays exact (every noise zero)."""
        return not (self.range_noise or self.angle_noise or self.dropout or self.spurious)

    def generator(self) -> np.random.Generator:
        """A generator of this noise's draws, at the start of its sequence."""
        return np.random.default_rng(int(self.noise_seed))


def jitter(directions: np.ndarray, params: NoiseParams, rng: np.random.Generator) -> np.ndarray:
    """Ray directions (N, 3) turned about the vertical by each ray's jitter (new array)."""
    if not params.angle_noise:
        return directions.copy()
    angle = rng.normal(0.0, params.angle_noise, len(directions))
    c, s = np.cos(angle), np.sin(angle)
    turned = directions.copy()
    turned[:, 0] = c * directions[:, 0] - s * directions[:, 1]
    turned[:, 1] = s * directions[:, 0] + c * directions[:, 1]
    return turned


def noisy_ranges(ranges: np.ndarray, cutoff: np.ndarray, params: NoiseParams,
                 rng: np.random.Generator) -> np.ndarray:
    """Readings (N,) [m] with noise on ``ranges`` (N,) [m], ``inf`` where nothing is hit.

    A noisy range stays within (0, ``cutoff``) (N,) [m]: one beyond it reads ``inf``, as the
    sensor reads nothing there.
    """
    out = np.array(ranges, dtype=float)
    hit = np.isfinite(out)
    if params.range_noise:
        out[hit] += rng.normal(0.0, params.range_noise, int(hit.sum()))
        out[hit] = np.maximum(out[hit], SPURIOUS_NEAREST / 10)
    if params.dropout or params.spurious:
        draw = rng.random(len(out))
        dropped = draw < params.dropout
        false = (draw >= params.dropout) & (draw < params.dropout + params.spurious)
        reach = np.where(hit, np.minimum(out, cutoff), cutoff)
        low = np.minimum(SPURIOUS_NEAREST, reach)
        out[false] = low[false] + rng.random(int(false.sum())) * (reach[false] - low[false])
        out[dropped] = np.inf
    out[out >= cutoff] = np.inf
    return out
