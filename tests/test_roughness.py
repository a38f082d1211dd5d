"""The noise the robot's own scans show, and the band the safety layer widens by."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mj.nav.roughness import NoiseBand, scan_roughness


def _scans(sigma: float, rays: int = 73, seed: int = 0, start: int = 0) -> list[np.ndarray]:
    """Three scans of a robot driving slowly toward a wall, with Gaussian range error.

    From the ``start``-th period on: 0.01 m nearer each period.
    """
    rng = np.random.default_rng(seed)
    bearings = np.linspace(-1.2, 1.2, rays)
    exact = [(2.0 - 0.01 * t) / np.cos(bearings) for t in range(start, start + 3)]
    return [r + rng.normal(0.0, sigma, rays) for r in exact]


def test_an_exact_scan_shows_no_noise():
    assert scan_roughness(*_scans(0.0)) < 1e-9


@pytest.mark.parametrize("sigma", [0.01, 0.02, 0.05])
def test_gaussian_range_error_is_measured(sigma):
    estimates = [scan_roughness(*_scans(sigma, rays=360, seed=seed)) for seed in range(20)]
    assert np.median(estimates) == pytest.approx(sigma, rel=0.15)


def test_edges_dropouts_and_spurious_returns_are_left_out():
    a, b, c = _scans(0.0, rays=100)
    b[::10] = 0.3  # a spurious short return on every tenth ray of the middle scan
    c[5::10] = np.inf  # a dropout
    a[7::10] += 1.0  # an edge passed through the ray
    assert scan_roughness(a, b, c) < 1e-9


def test_too_few_rays_or_unlike_scans_give_no_estimate():
    nothing = np.full(10, np.inf)
    assert math.isnan(scan_roughness(nothing, nothing, nothing))
    assert math.isnan(scan_roughness(np.ones(5), np.ones(5), np.ones(6)))


def test_the_band_follows_the_scans_and_waits_out_turns():
    exact, noisy = NoiseBand(), NoiseBand()
    for t in range(60):
        assert exact.update(_scans(0.0, start=t)[0], (0.005 * t, 0.0), 0.0) == 0.0
        noisy.update(_scans(0.02, seed=t, start=t)[0], (0.005 * t, 0.0), 0.0)
    assert noisy.sigma == pytest.approx(0.02, rel=0.3)
    assert noisy.band == pytest.approx(0.005 * math.ceil(2.5 * noisy.sigma / 0.005))
    assert noisy.band >= 2.0 * 0.02
    # While the heading turns, scans say nothing of the noise: the estimate stays.
    turning = NoiseBand()
    for t in range(30):
        turning.update(_scans(0.02, seed=t, start=t)[0], (0.0, 0.0), 0.05 * t)
    assert math.isnan(turning.sigma) and turning.band == 0.0


def test_scans_taken_at_speed_say_nothing_of_the_noise():
    # Exact ranges that curve in time, as a ray's to a post the robot passes at speed: their
    # residual is no range error. Taken while the robot moves 0.05 m a period they are left
    # out; the same ranges from a robot standing would read as 0.02 m of noise.
    def curving(t):
        return 2.0 + 0.024 * (-1.0) ** t * np.linspace(0.5, 1.5, 73)

    fast, still = NoiseBand(), NoiseBand()
    for t in range(40):
        fast.update(curving(t), (0.05 * t, 0.0), 0.0)
        still.update(curving(t), (0.0, 0.0), 0.0)
    assert math.isnan(fast.sigma) and fast.band == 0.0
    assert still.sigma > 0.01 and still.band > 0.0
