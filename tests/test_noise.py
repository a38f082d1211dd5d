"""Sensor noise: the model's draws, and the noisy scan a run's robot sees in MuJoCo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mj.errors import ModelError, ParameterError
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.noise import SPURIOUS_NEAREST, NoiseParams, jitter, noisy_ranges
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.loop import run
from apf_mj.sim.sensing import read_ranges

CUTOFF = np.full(20_000, 5.0)


def _ranges(rng: np.random.Generator) -> np.ndarray:
    ranges = rng.uniform(0.3, 4.5, len(CUTOFF))
    ranges[::4] = np.inf  # a quarter see nothing
    return ranges


def test_no_noise_leaves_the_scan_exact():
    rng = np.random.default_rng(1)
    ranges = _ranges(rng)
    assert NoiseParams().exact
    assert np.array_equal(noisy_ranges(ranges, CUTOFF, NoiseParams(), rng), ranges)


def test_range_noise_has_the_asked_spread_and_keeps_misses():
    ranges = _ranges(np.random.default_rng(2))
    noisy = noisy_ranges(ranges, CUTOFF, NoiseParams(range_noise=0.02), np.random.default_rng(3))
    hit = np.isfinite(ranges)
    assert np.all(np.isinf(noisy[~hit]))
    error = noisy[hit] - ranges[hit]
    assert abs(float(np.std(error)) - 0.02) < 0.001
    assert abs(float(np.mean(error))) < 0.001


def test_dropouts_and_spurious_returns_come_at_their_rates_and_within_reach():
    ranges = _ranges(np.random.default_rng(4))
    params = NoiseParams(dropout=0.05, spurious=0.1)
    noisy = noisy_ranges(ranges, CUTOFF, params, np.random.default_rng(5))
    hit = np.isfinite(ranges)
    dropped = hit & np.isinf(noisy)
    assert abs(dropped.sum() / hit.sum() - 0.05) < 0.01
    short = np.isfinite(noisy) & (noisy < np.where(hit, ranges, np.inf) - 1e-12)
    assert abs(short.sum() / len(noisy) - 0.1) < 0.01
    assert np.all(noisy[short] >= SPURIOUS_NEAREST)
    assert np.all(noisy[short & ~hit] < 5.0)
    # Whatever is neither dropped nor false is as it was: no range noise was asked for.
    same = ~dropped & ~short
    assert np.array_equal(noisy[same], ranges[same])


def test_the_same_seed_gives_the_same_noise():
    ranges = _ranges(np.random.default_rng(6))
    params = NoiseParams(range_noise=0.05, dropout=0.02, spurious=0.01, noise_seed=7)
    first = noisy_ranges(ranges, CUTOFF, params, params.generator())
    again = noisy_ranges(ranges, CUTOFF, params, params.generator())
    other = noisy_ranges(ranges, CUTOFF, params, NoiseParams(noise_seed=8).generator())
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)


def test_jitter_turns_rays_about_the_vertical_by_the_asked_spread():
    directions = np.tile([1.0, 0.0, 0.0], (20_000, 1))
    turned = jitter(directions, NoiseParams(angle_noise=0.01), np.random.default_rng(9))
    assert np.allclose(np.linalg.norm(turned, axis=1), 1.0)
    assert np.all(turned[:, 2] == 0.0)
    assert abs(float(np.std(np.arctan2(turned[:, 1], turned[:, 0]))) - 0.01) < 0.0005


@pytest.mark.parametrize(("values", "words"), [
    ({"range_noise": -0.1}, "range_noise must be >= 0"),
    ({"dropout": 0.7, "spurious": 0.4}, "sum to at most 1"),
    ({"angle_noise": 1.0}, "angle_noise must be at most 0.5"),
    ({"dropout": math.nan}, "dropout must be finite"),
])
def test_impossible_noise_is_refused_naming_the_setting(values, words):
    with pytest.raises(ParameterError, match=words):
        NoiseParams(**values)


def test_settings_take_noise_by_name():
    settings = Settings().with_values({"range_noise": "0.02", "dropout": "0.01"})
    assert settings.noise == NoiseParams(range_noise=0.02, dropout=0.01)


def _noisy_robot(tmp_path, numerics: str):
    text = default_robot().read_text()
    path = tmp_path / "noisy_robot.xml"
    path.write_text(text.replace("<custom>", f"<custom>{numerics}", 1))
    return path


def test_a_robot_file_sets_its_noise_and_a_run_replaces_what_it_gives(worlds, tmp_path):
    robot = _noisy_robot(tmp_path, '<numeric name="range_noise" data="0.03"/>'
                                   '<numeric name="noise_seed" data="4"/>')
    scenario = load_scenario(worlds["empty"], robot)
    assert scenario.robot.noise == NoiseParams(range_noise=0.03, noise_seed=4)
    mine = controller_for(scenario.robot, "modified")
    assert mine.scan_noise == NoiseParams(range_noise=0.03, noise_seed=4)
    theirs = controller_for(scenario.robot, "modified",
                            Settings().with_values({"dropout": 0.01, "noise_seed": 9}))
    assert theirs.scan_noise == NoiseParams(range_noise=0.03, dropout=0.01, noise_seed=9)


def test_a_robot_file_with_impossible_noise_is_refused(worlds, tmp_path):
    robot = _noisy_robot(tmp_path, '<numeric name="dropout" data="2"/>')
    with pytest.raises(ModelError, match="robot noise numerics: .*dropout"):
        load_scenario(worlds["empty"], robot)


def test_the_run_sees_noisy_readings_and_a_vanishing_jitter_casts_the_same_rays(worlds):
    scenario = load_scenario(worlds["clutter"], default_robot())
    exact = read_ranges(scenario.robot, Episode(scenario, RunConfig()).data)
    noisy = read_ranges(scenario.robot, Episode(
        scenario, RunConfig(), NoiseParams(range_noise=0.05)).data)
    hit = np.isfinite(exact)
    assert hit.any()
    assert np.array_equal(np.isfinite(noisy), hit)
    assert np.all(noisy[hit] != exact[hit])
    recast = read_ranges(scenario.robot, Episode(
        scenario, RunConfig(), NoiseParams(angle_noise=1e-12)).data)
    assert np.allclose(recast, exact, rtol=0, atol=1e-9, equal_nan=False)


def test_a_noisy_run_is_repeatable_and_differs_from_the_exact_one(worlds):
    scenario = load_scenario(worlds["clutter"], default_robot())
    config = RunConfig(time_limit=12.0)
    noisy = Settings().with_values({"range_noise": 0.05, "dropout": 0.05})

    def drive(settings: Settings):
        return run(scenario, controller_for(scenario.robot, "modified", settings), config)

    first, again, exact = drive(noisy), drive(noisy), drive(Settings())
    assert (first.path_length, first.min_clearance) == (again.path_length, again.min_clearance)
    assert first.path_length != exact.path_length


def test_a_world_with_movers_gets_the_noisy_scan_after_every_period():
    from pathlib import Path

    world = Path(__file__).resolve().parent.parent / "examples" / "worlds" / "crossing.xml"
    scenario = load_scenario(world, default_robot())
    assert scenario.movers, "the example world has movers"
    exact, noisy = Episode(scenario, RunConfig()), Episode(scenario, RunConfig(),
                                                           NoiseParams(range_noise=0.05))
    for _ in range(5):
        exact.advance()
        noisy.advance()
    clean, seen = read_ranges(scenario.robot, exact.data), read_ranges(scenario.robot, noisy.data)
    hit = np.isfinite(clean) & np.isfinite(seen)
    assert hit.any()
    assert np.all(seen[hit] != clean[hit])
    assert float(np.max(np.abs(seen[hit] - clean[hit]))) < 0.5
