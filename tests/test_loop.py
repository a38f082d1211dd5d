"""The one loop (:func:`apf_mj.sim.loop.step_runs`): how each run ends, and what observers see.

A run watched by observers (exact clearance at every update) must be the run nobody watches
(a lower bound of the clearance where it decides the same), to the last bit of its outcome.
"""

import contextlib
import math

import mujoco
import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot, robot_path
from apf_mj.model.robot import reach_beyond_footprint
from apf_mj.model.world import ObstacleContacts, load_scenario
from apf_mj.nav.methods import controller_for
from apf_mj.sim import episode as episode_module
from apf_mj.sim import loop, stepping
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.outcome import Status


def _scenario(world: str, robot: str = "diffbot"):
    return load_scenario(builtin_worlds()[world], robot_path(robot))


def _same(a, b) -> None:
    x, y = a.to_dict(), b.to_dict()
    for timed in ("wall_time", "realtime_factor"):
        x.pop(timed), y.pop(timed)
    assert x == y


class _Probe:
    """Keeps every update's numbers, and may act at one update."""

    def __init__(self, at: int = -1, act=None) -> None:
        self.updates, self.outcome, self.at, self.act = [], None, at, act

    def on_start(self, scenario, controller, config) -> None:
        self.updates.clear()

    def on_step(self, info) -> None:
        self.updates.append((
            info.iteration, info.time, info.position.tolist(), info.yaw, info.goal_distance,
            info.clearance, info.percept.points.tolist(), info.percept.ranges.tolist(),
            info.percept.labels.tolist(), np.nan_to_num(info.percept.hits, nan=9.0).tolist(),
            info.command.field.attractive.tolist(), info.command.field.repulsive.tolist(),
            tuple(info.command.twist), tuple(info.command.wheels),
            info.command.obstacles.tolist(), info.command.mode, info.measured,
            info.goal.tolist(), info.data.ctrl.tolist()))
        if info.iteration == self.at and self.act is not None:
            self.act(info)

    def on_end(self, outcome) -> None:
        self.outcome = outcome


class _Quiet:
    """An observer that looks at nothing: the run is watched, so every clearance is exact."""

    def on_start(self, scenario, controller, config) -> None:
        pass

    def on_step(self, info) -> None:
        pass

    def on_end(self, outcome) -> None:
        pass


@pytest.mark.parametrize("world,robot,method,limit,status", [
    ("empty", "diffbot", "modified", 30.0, "reached"),
    ("gnron", "jackal", "classic", 60.0, "stuck"),         # the local minimum
    ("symmetric", "jackal", "modified", 60.0, "stuck"),    # before a symmetric obstacle
    ("narrow_gap", "diffbot", "classic", 7.37, "timeout"),  # the last period shortened
    ("u_trap", "diffbot", "modified", 12.0, "timeout"),     # near the walls: checked steps
    ("u_trap", "diffbot", "escape", 12.0, "timeout"),
])
def test_a_watched_run_ends_as_an_unwatched_one(world, robot, method, limit, status):
    config = RunConfig(time_limit=limit, stuck_window=8.0)
    outcomes = []
    for observers in ((), (_Quiet(),)):
        scenario = _scenario(world, robot)
        controller = controller_for(scenario.robot, method)
        outcomes.append(loop.run(scenario, controller, config, observers))
    _same(*outcomes)
    assert outcomes[0].status == status
    if world == "narrow_gap":
        # The last period stops at the limit, to within one physics step.
        step = scenario.model.opt.timestep
        assert limit <= outcomes[0].sim_time < limit + step


def test_observers_see_every_update_and_the_outcome():
    scenario = _scenario("clutter")
    controller = controller_for(scenario.robot, "modified")
    probe = _Probe()
    outcome = loop.run(scenario, controller, RunConfig(time_limit=6.0), [probe])
    assert probe.outcome == outcome
    assert len(probe.updates) == outcome.iterations > 290
    assert [u[0] for u in probe.updates] == list(range(outcome.iterations))
    # The wheels commanded at an update are the actuators' controls the physics steps with.
    assert all(list(u[13]) == u[18] for u in probe.updates)


@pytest.mark.parametrize("end", ["stop", "ctrl-c", "warned"])
def test_a_run_ended_from_outside_ends_as_it_was_told(end):
    def act(info):
        if end == "ctrl-c":
            raise KeyboardInterrupt
        if end == "warned":
            info.data.qvel[0] = math.nan  # MuJoCo resets the state and warns

    scenario = _scenario("clutter")
    controller = controller_for(scenario.robot, "modified")
    probe = _Probe(at=40, act=act)
    stop = _stop_after(probe, 40) if end == "stop" else None
    warned = (pytest.warns(RuntimeWarning, match="MuJoCo: Nan, Inf or huge value in QVEL")
              if end == "warned" else contextlib.nullcontext())
    with warned:
        outcome = loop.run(scenario, controller, RunConfig(time_limit=5.0), [probe], stop)
    assert probe.outcome == outcome
    expected = {"stop": ("interrupted", "SIGTERM"), "ctrl-c": ("interrupted", "SIGINT"),
                "warned": ("diverged", "mjWARN_BADQVEL")}[end]
    assert (outcome.status, outcome.detail) == expected
    assert outcome.iterations == 41


def _stop_after(probe: _Probe, updates: int):
    return lambda: "SIGTERM" if len(probe.updates) > updates else None


def _crate(tmp_path):
    path = tmp_path / "crate.xml"
    path.write_text("""<mujoco><worldbody><geom name="floor" type="plane" size="5 5 0.05"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
      <geom name="crate" type="box" size="0.05 0.6 0.2" pos="1.2 0 0.2"/></worldbody></mujoco>""")
    return path


def _reckless(scenario):
    """A classic controller with no repulsion to speak of, no braking and no safety layer."""
    controller = controller_for(scenario.robot, "classic", None)
    controller.retune({"eta": 1e-12, "rho0": 0.05, "safety": 0.0, "stop_margin": 1e-6,
                       "brake_fraction": 100.0, "ahead_angle": 1e-6})
    return controller


def test_a_collision_between_updates_ends_the_run(tmp_path):
    path = _crate(tmp_path)
    outcomes = []
    for observers in ((), (_Quiet(),)):
        scenario = load_scenario(path, default_robot())
        outcomes.append(loop.run(scenario, _reckless(scenario), RunConfig(time_limit=20.0),
                                 observers))
    _same(*outcomes)
    assert outcomes[0].status == Status.COLLISION.value
    assert outcomes[0].detail.startswith("touched crate")
    assert outcomes[0].detail.endswith("between controller updates")


class _Contacts:
    """Looks for a contact with an obstacle at every update, as the loop no longer does."""

    def on_start(self, scenario, controller, config) -> None:
        self.contacts = ObstacleContacts(scenario.model, scenario.robot, scenario.obstacles)
        self.found = []

    def on_step(self, info) -> None:
        self.found.append(self.contacts.hit(info.data))

    def on_end(self, outcome) -> None:
        pass


def test_an_update_finds_no_contact_its_period_did_not(monkeypatch, tmp_path):
    # The loop looks for contacts at the first update only: every later update follows a
    # period either checked after each step or begun beyond the guard. At every update, in
    # runs that touch, there must be nothing to find; with the guard taken away, there is.
    path = _crate(tmp_path)

    def drive(config):
        scenario = load_scenario(path, default_robot())
        probe = _Contacts()
        return loop.run(scenario, _reckless(scenario), config, [probe]), probe.found

    for period in (0.02, 0.1):
        outcome, found = drive(RunConfig(control_period=period, time_limit=20.0))
        assert outcome.status == Status.COLLISION.value
        assert outcome.detail.endswith("between controller updates")
        assert found and set(found) == {None}
    monkeypatch.setattr(episode_module, "guard_distance", lambda *args: -math.inf)
    outcome, found = drive(RunConfig(time_limit=5.0))
    assert outcome.status != Status.COLLISION.value and "crate" in found


def test_the_controller_is_left_with_the_last_update_s_wheels():
    scenario = _scenario("clutter")
    controller = controller_for(scenario.robot, "modified")
    probe = _Probe()
    loop.run(scenario, controller, RunConfig(time_limit=2.0), [probe])
    assert tuple(controller.wheels) == probe.updates[-1][13] and controller.wheels.left != 0.0


def test_an_observer_that_retunes_the_controller_is_heard():
    class Retune:
        def on_start(self, scenario, controller, config):
            self.controller = controller

        def on_step(self, info):
            if info.iteration == 50:
                self.controller.retune({"eta": 20.0, "rho0": 1.5})

        def on_end(self, outcome):
            pass

    runs = []
    for observers in ((_Probe(),), (_Probe(), Retune())):
        scenario = _scenario("clutter")
        loop.run(scenario, controller_for(scenario.robot, "modified"), RunConfig(time_limit=4.0),
                 observers)
        runs.append(observers[0].updates)
    assert runs[0][:51] == runs[1][:51]
    assert runs[0][-1][2] != runs[1][-1][2]  # driven by the new gains: elsewhere at the end


def test_a_ctrl_c_in_an_observers_end_leaves_the_outcome():
    class Interrupted:
        def on_start(self, *args):
            pass

        def on_step(self, info):
            pass

        def on_end(self, outcome):
            raise KeyboardInterrupt

    scenario = _scenario("gnron")
    outcome = loop.run(scenario, controller_for(scenario.robot, "classic"),
                       RunConfig(time_limit=1.0), [Interrupted()])
    assert outcome.status == "timeout"


def test_a_time_limit_of_ages_steps_whole_periods():
    # ceil((limit - t) / timestep) is beyond any integer: it must not wrap round.
    scenario = _scenario("clutter")
    probe = _Probe()
    outcome = loop.run(scenario, controller_for(scenario.robot, "modified"),
                       RunConfig(time_limit=1e17), [probe], _stop_after(probe, 100))
    assert outcome.status == "interrupted" and outcome.sim_time == pytest.approx(2.0, abs=0.03)


def test_a_state_gone_bad_without_a_warning_ends_the_run(monkeypatch):
    # MuJoCo catches a bad state at the next step and warns; the loop's own finiteness check
    # is for what gets past it. Here the periods' physics itself leaves a NaN behind.
    original = stepping.step_period

    def spoiled(model, data, nstep, every=False, opt=None):
        original(model, data, nstep, every, opt)
        if data.time > 1.0:
            data.qvel[0] = math.nan

    monkeypatch.setattr(stepping, "step_period", spoiled)
    scenario = _scenario("empty")
    outcome = loop.run(scenario, controller_for(scenario.robot, "modified"),
                       RunConfig(time_limit=5.0))
    assert (outcome.status, outcome.detail) == ("diverged", "non-finite state")
    assert 1.0 < outcome.sim_time < 1.05


def _bumper_robot(tmp_path):
    """The diffbot with a bumper 0.27 m past its footprint, as a user's robot might have."""
    text = robot_path("diffbot").read_text()
    anchor = '<geom name="footprint"'
    assert anchor in text
    bumper = ('<geom name="bumper" class="collision" type="box" size="0.02 0.1 0.02" '
              'pos="0.45 0 0.02" mass="0.01"/>\n      ')
    robot = tmp_path / "bumper.xml"
    robot.write_text(text.replace(anchor, bumper + anchor, 1))
    return robot


@pytest.mark.parametrize("case", ["a bumper past the footprint", "a wall's contact margin"])
def test_what_touches_beyond_the_footprint_ends_the_run(case, tmp_path):
    # Parts past the footprint and contact margins widen the guard, so a contact cannot begin
    # beyond it, and the loop's first-update-only contact check holds for them too.
    margin = ' margin="0.3"' if "margin" in case else ""
    world = tmp_path / "wall.xml"
    world.write_text(f"""<mujoco><worldbody><geom name="floor" type="plane" size="5 5 0.05"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
      <geom name="wall"{margin} type="box" size="0.05 1.5 0.2" pos="1.5 0 0.2"/>
      </worldbody></mujoco>""")
    robot = _bumper_robot(tmp_path) if "bumper" in case else default_robot()
    outcomes = []
    for observers in ((), (_Quiet(),)):
        scenario = load_scenario(world, robot)
        outcomes.append(loop.run(scenario, _reckless(scenario),
                                 RunConfig(time_limit=15.0, stuck_window=5.0), observers))
    _same(*outcomes)
    assert outcomes[0].status == Status.COLLISION.value
    assert outcomes[0].detail.startswith("touched wall")
    episode = Episode(load_scenario(world, robot), RunConfig())
    bare = tmp_path / "bare.xml"  # the wall without its margin
    bare.write_text(world.read_text().replace(margin, ""))
    plain = Episode(load_scenario(bare, default_robot()), RunConfig())
    beyond = reach_beyond_footprint(episode.scenario.model, episode.scenario.robot,
                                    episode.data)
    assert reach_beyond_footprint(plain.scenario.model, plain.scenario.robot, plain.data) == 0.0
    if "bumper" in case:
        # Its corner (0.47, 0.1) past the diffbot's footprint, a cylinder of radius 0.2.
        assert beyond == pytest.approx(math.hypot(0.47, 0.1) - 0.2, abs=1e-6)
        assert episode.guard > plain.guard + beyond
    else:
        assert beyond == 0.0 and episode.guard == pytest.approx(plain.guard + 0.3 - 0.05)


@pytest.mark.parametrize(("world", "robot", "method"), [
    ("clutter", "diffbot", "modified"), ("gnron", "jackal", "classic"),
    ("u_trap", "diffbot", "modified")])
def test_a_field_run_in_one_kernel_call_is_the_controller_s_run(world, robot, method,
                                                                  monkeypatch):
    # FieldDrivers senses and steers in one kernel call; ControllerDrivers through the
    # perception and the controller, call by call: every update the same, bit for bit.
    from apf_mj.sim.field_drivers import FieldDrivers

    runs = []
    for fits in (True, False):
        if not fits:
            monkeypatch.setattr(FieldDrivers, "fits", staticmethod(lambda *args: False))
        scenario = _scenario(world, robot)
        controller = controller_for(scenario.robot, method)
        probe = _Probe()
        outcome = loop.run(scenario, controller, RunConfig(time_limit=8.0), [probe])
        runs.append((outcome, probe.updates, controller.wheels))
    (a, ua, wa), (b, ub, wb) = runs
    _same(a, b)
    assert ua == ub and wa == wb and len(ua) == a.iterations > 300


def test_only_a_plain_field_controller_through_its_own_rays_runs_in_one_kernel_call():
    from apf_mj.nav.controller import Controller
    from apf_mj.sim.field_drivers import FieldDrivers
    from apf_mj.sim.sensing import RangefinderPerception

    class Halved(Controller):
        pass

    scenario, elsewhere = _scenario("empty"), _scenario("gnron")
    plain = controller_for(scenario.robot, "modified")
    rays = RangefinderPerception(scenario.robot)
    assert FieldDrivers.fits(plain, rays, scenario.robot)
    assert not FieldDrivers.fits(controller_for(scenario.robot, "escape"), rays, scenario.robot)
    assert not FieldDrivers.fits(Halved(plain.method, plain.params, plain.drive, plain.radius),
                                 rays, scenario.robot)
    assert not FieldDrivers.fits(plain, RangefinderPerception(elsewhere.robot), scenario.robot)


def _ends(**changes):
    values = dict(goal_tolerance=0.15, time_limit=10.0, stuck_window=2.0, stuck_progress=0.1,
                  stuck_motion=0.5, timestep=0.002)
    return episode_module.Ends(**{**values, **changes})


def test_the_verdict_of_each_end():
    verdict, ends = episode_module.verdict, _ends()

    def fresh():
        return np.array([math.inf, 0.0]), np.zeros(4)

    progress, motion = fresh()
    assert verdict(ends, progress, motion, 1.0, 0.15, 0.0, 0.0, True, 10) == (
        episode_module.REACHED, 10)
    assert progress[0] == math.inf  # a run that reached its goal watches nothing more

    def ends_at(field, step):
        """No progress at all, the robot moving ``step`` [m] an update; the first end."""
        progress, motion = fresh()
        for k in range(20):
            found, _ = verdict(ends, progress, motion, 0.25 * k, 3.0, step * k, 0.0, field, 10)
            if found != episode_module.GOING:
                return found, k
        return found, None

    # No progress for more than the 2 s window (at 2.25 s): stuck in the field mode, and in
    # another mode only where the robot also stayed put.
    assert ends_at(True, 0.3) == (episode_module.STUCK, 9)
    assert ends_at(False, 0.0) == (episode_module.STUCK, 9)
    assert ends_at(False, 0.3) == (episode_module.GOING, None)
    progress, motion = fresh()
    assert verdict(ends, progress, motion, 10.0, 3.0, 0.0, 0.0, True, 10)[0] == \
        episode_module.TIMEOUT


def test_the_last_period_stops_at_the_time_limit():
    verdict, ends = episode_module.verdict, _ends(time_limit=1.0)
    for now, steps in ((0.5, 10), (0.99, 5), (0.9985, 1), (0.9, 10)):
        found, nstep = verdict(ends, np.array([math.inf, 0.0]), np.zeros(4), now, 3.0, 0.0,
                               0.0, True, 10)
        assert found == episode_module.GOING and nstep == steps
    # A limit of ages: no integer overflows, and whole periods.
    found, nstep = verdict(_ends(time_limit=1e17), np.array([math.inf, 0.0]), np.zeros(4),
                           1.0, 3.0, 0.0, 0.0, True, 10)
    assert (found, nstep) == (episode_module.GOING, 10)


def test_an_observation_tracks_the_path_and_the_goal():
    scenario = _scenario("clutter")
    episode = Episode(scenario, RunConfig())
    start = scenario.robot.pose(episode.data)[0]
    position, yaw, distance, near = episode.observe()
    assert position.tolist() == start.tolist() and episode.path_length == 0.0
    assert distance == pytest.approx(float(np.linalg.norm(episode.goal - start)))
    assert near == pytest.approx(episode.clearance.nearest(episode.data))
    adr = scenario.robot.qpos_adr
    episode.data.qpos[adr:adr + 2] += (0.3, 0.4)  # moved 0.5 m, as a step of the physics would
    mujoco.mj_forward(scenario.model, episode.data)
    moved, _, _, _ = episode.observe()
    assert moved.tolist() == (start + (0.3, 0.4)).tolist()
    assert episode.path_length == pytest.approx(0.5)
    # Unwatched, the clearance may be a lower bound, but never above the exact one.
    assert episode.observe(exact=False)[3] <= episode.clearance.nearest(episode.data) + 1e-12



def test_the_judge_takes_the_observation_s_numbers_unless_the_monitors_started_again():
    # The verdict's numbers are worked out with the observation. Where a new mode starts the
    # monitors again in between, the judge works them out anew: the new window starts at this
    # update, as it did when the judge alone worked them out.
    config = RunConfig(stuck_window=0.05)  # a robot at rest is stuck after 0.06 s
    ends = {}
    for escape_at in (None, 3):
        episode = Episode(_scenario("clutter"), config)
        for k in range(20):
            _, _, distance, _ = episode.observe()
            episode.command((0.0, 0.0), "escape" if k == escape_at else episode.mode)
            if episode.judge():
                break
            if k == escape_at:  # the window starts here, on this update's numbers
                now = episode.data.time
                assert episode._progress.state.tolist() == [distance, now]
                assert episode._motion.state.tolist() == [1.0, episode.x, episode.y, now]
            episode.advance()
        ends[escape_at] = (k, episode.status)
    assert ends[None] == (3, Status.STUCK)  # no progress for the field mode's window
    # In the escape mode, stuck once it stayed put too, a window after the mode began.
    assert ends[3] == (6, Status.STUCK)


def test_a_stuck_run_says_why_its_controller_chose_the_mode_it_ended_in():
    # The reason is the controller's for the mode the run was judged in, and only then.
    import dataclasses

    from apf_mj.nav.controller import Command, Controller
    from apf_mj.nav.drive import Twist, WheelSpeeds
    from apf_mj.nav.fields import Field

    class Standing(Controller):
        """Stands still, its command in the mode ``shown``."""

        shown = "field"

        def update(self, position, yaw, goal, percept, dt):
            return Command(Field(np.zeros(2), np.zeros(2)), Twist(0.0, 0.0),
                           WheelSpeeds(0.0, 0.0), np.zeros((0, 2)), self.shown)

    scenario = _scenario("empty")
    base = controller_for(scenario.robot, "modified")
    details = {}
    for shown, mode in (("boxed in", "boxed in"), ("dodge", "boxed in"), ("field", "field")):
        controller = Standing(**{f.name: getattr(base, f.name)
                                 for f in dataclasses.fields(base)})
        controller.shown = shown
        controller.mode, controller.reason = mode, "4 recoveries at this place"
        outcome = loop.run(scenario, controller, RunConfig(stuck_window=0.2, time_limit=5.0))
        assert outcome.status == "stuck"
        details[shown] = outcome.detail
    assert details["boxed in"].endswith("while in boxed in (4 recoveries at this place)")
    assert "recoveries" not in details["dodge"]  # the command's mode is not the controller's
    assert details["field"].endswith("in 0.2 s (4 recoveries at this place)")
