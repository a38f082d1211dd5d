"""A fused run (:mod:`apf_mj.sim.fused`) is the generic loop's run, to the last bit.

The generic loop (:func:`apf_mj.sim.loop.step_runs`) is the reference: every end a run can
come to, and every update its observers see, must be the same either way.
"""

import math

import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot, robot_path
from apf_mj.model.robot import reach_beyond_footprint
from apf_mj.model.world import ObstacleContacts, load_scenario
from apf_mj.nav import compiled
from apf_mj.nav.methods import controller_for
from apf_mj.sim import fused, loop
from apf_mj.sim.inbox import Inbox
from apf_mj.sim.loop import RunConfig, Status
from apf_mj.sim.sensing import RangefinderPerception


def _scenario(world: str, robot: str = "diffbot"):
    return load_scenario(builtin_worlds()[world], robot_path(robot))


def _generic(scenario, controller, config, observers=(), stop=None):
    """What :func:`apf_mj.sim.loop.run` does for a run it does not fuse."""
    episode = loop.Episode(scenario, config)
    perception = loop.make_perception(scenario, config, episode.clearance, controller.reach)
    controller.reset()
    for observer in observers:
        observer.on_start(scenario, controller, config)
    drivers = loop.ControllerDrivers([episode], [controller], [perception], [None])
    return loop.step_runs([episode], drivers, [controller.method], [list(observers)], stop)[0]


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


@pytest.mark.parametrize("world,robot,method,limit", [
    ("empty", "diffbot", "modified", 30.0),      # reached
    ("gnron", "jackal", "classic", 60.0),        # stuck in the local minimum
    ("symmetric", "jackal", "modified", 60.0),   # reached around a symmetric obstacle
    ("narrow_gap", "diffbot", "classic", 7.37),  # timeout, the last period shortened
    ("u_trap", "diffbot", "modified", 12.0),     # close to the walls: stepped with checks
])
def test_a_fused_run_ends_as_the_generic_loop_ends_it(world, robot, method, limit):
    config = RunConfig(time_limit=limit, stuck_window=8.0)
    outcomes = []
    for fuse in (False, True):
        scenario = _scenario(world, robot)
        controller = controller_for(scenario.robot, method)
        if fuse:
            outcomes.append(loop.run(scenario, controller, config))
        else:
            outcomes.append(_generic(scenario, controller, config))
    _same(*outcomes)
    if world == "narrow_gap":
        # The last period stops at the limit, to within one physics step.
        step = scenario.model.opt.timestep
        assert outcomes[0].status == "timeout"
        assert limit <= outcomes[0].sim_time < limit + step


def test_observers_see_the_same_updates_either_way():
    config = RunConfig(time_limit=6.0)
    probes = []
    for fuse in (False, True):
        scenario = _scenario("clutter")
        controller = controller_for(scenario.robot, "modified")
        probe = _Probe()
        run = loop.run if fuse else _generic
        outcome = run(scenario, controller, config, [probe])
        assert probe.outcome == outcome
        probes.append(probe)
    assert len(probes[0].updates) == probes[0].outcome.iterations > 290
    assert probes[0].updates == probes[1].updates


def test_the_fused_loop_is_the_one_a_plain_field_run_takes(monkeypatch):
    calls = []
    original = fused.run_fused
    monkeypatch.setattr(fused, "run_fused", lambda *a: calls.append(1) or original(*a))
    config = RunConfig(time_limit=1.0)
    for method, perception, inbox, taken in [("modified", "rangefinder", None, True),
                                             ("classic", "rangefinder", None, True),
                                             ("modified", "oracle", None, False),
                                             ("escape", "rangefinder", None, False),
                                             ("modified", "rangefinder", Inbox(), False)]:
        scenario = _scenario("empty")
        controller = controller_for(scenario.robot, method)
        calls.clear()
        loop.run(scenario, controller, RunConfig(time_limit=1.0, perception=perception),
                 inbox=inbox)
        assert bool(calls) is taken, (method, perception)
    with compiled.numpy_only():
        calls.clear()
        scenario = _scenario("empty")
        loop.run(scenario, controller_for(scenario.robot, "modified"), config)
        assert not calls


@pytest.mark.parametrize("end", ["stop", "ctrl-c", "warned"])
def test_a_run_ended_from_outside_ends_alike(end):
    def act(info):
        if end == "ctrl-c":
            raise KeyboardInterrupt
        if end == "warned":
            info.data.qvel[0] = math.nan  # MuJoCo resets the state and warns

    outcomes = []
    for fuse in (False, True):
        scenario = _scenario("clutter")
        controller = controller_for(scenario.robot, "modified")
        probe = _Probe(at=40, act=act)
        stop = _stop_after(probe, 40) if end == "stop" else None
        run = loop.run if fuse else _generic
        outcomes.append(run(scenario, controller, RunConfig(time_limit=5.0), [probe], stop))
        assert probe.outcome == outcomes[-1]
    _same(*outcomes)
    status, detail = outcomes[0].status, outcomes[0].detail
    expected = {"stop": ("interrupted", "SIGTERM"), "ctrl-c": ("interrupted", "SIGINT"),
                "warned": ("diverged", "mjWARN_BADQVEL")}[end]
    assert (status, detail) == expected


def _stop_after(probe: _Probe, updates: int):
    return lambda: "SIGTERM" if len(probe.updates) > updates else None


def test_a_collision_ends_a_fused_run_as_the_generic_loop_ends_it(tmp_path):
    path = tmp_path / "crate.xml"
    path.write_text("""<mujoco><worldbody><geom name="floor" type="plane" size="5 5 0.05"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
      <geom name="crate" type="box" size="0.05 0.6 0.2" pos="1.2 0 0.2"/></worldbody></mujoco>""")
    outcomes = []
    for fuse in (False, True):
        scenario = load_scenario(path, default_robot())
        controller = controller_for(scenario.robot, "classic", None)
        # No repulsion to speak of, no braking, no safety layer: it drives into the crate.
        controller.retune({"eta": 1e-12, "rho0": 0.05, "safety": 0.0, "stop_margin": 1e-6,
                           "brake_fraction": 100.0, "ahead_angle": 1e-6})
        run = loop.run if fuse else _generic
        outcomes.append(run(scenario, controller, RunConfig(time_limit=20.0)))
    _same(*outcomes)
    assert outcomes[0].status == Status.COLLISION.value
    assert outcomes[0].detail.startswith("touched crate")
    assert outcomes[0].detail.endswith("between controller updates")


class _Contacts:
    """Looks for a contact with an obstacle at every update, as the loops no longer do."""

    def on_start(self, scenario, controller, config) -> None:
        self.contacts = ObstacleContacts(scenario.model, scenario.robot, scenario.obstacles)
        self.found = []

    def on_step(self, info) -> None:
        self.found.append(self.contacts.hit(info.data))

    def on_end(self, outcome) -> None:
        pass


@pytest.mark.parametrize("fuse", [False, True])
def test_an_update_finds_no_contact_its_period_did_not(monkeypatch, tmp_path, fuse):
    # Both loops look for contacts at the first update only: every later update follows a
    # period either checked after each step or begun beyond the guard. At every update, in
    # runs that touch, there must be nothing to find; with the guard taken away, there is.
    path = tmp_path / "crate.xml"
    path.write_text("""<mujoco><worldbody><geom name="floor" type="plane" size="5 5 0.05"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
      <geom name="crate" type="box" size="0.05 0.6 0.2" pos="1.2 0 0.2"/></worldbody></mujoco>""")
    run = loop.run if fuse else _generic

    def drive(config):
        scenario = load_scenario(path, default_robot())
        controller = controller_for(scenario.robot, "classic", None)
        controller.retune({"eta": 1e-12, "rho0": 0.05, "safety": 0.0, "stop_margin": 1e-6,
                           "brake_fraction": 100.0, "ahead_angle": 1e-6})
        probe = _Contacts()
        return run(scenario, controller, config, [probe]), probe.found

    for period in (0.02, 0.1):
        outcome, found = drive(RunConfig(control_period=period, time_limit=20.0))
        assert outcome.status == Status.COLLISION.value
        assert outcome.detail.endswith("between controller updates")
        assert found and set(found) == {None}
    monkeypatch.setattr(loop, "_guard_distance", lambda *args: -math.inf)
    outcome, found = drive(RunConfig(time_limit=5.0))
    assert outcome.status != Status.COLLISION.value and "crate" in found


def test_the_controller_ends_a_fused_run_where_the_generic_loop_leaves_it():
    wheels = []
    for fuse in (False, True):
        scenario = _scenario("clutter")
        controller = controller_for(scenario.robot, "modified")
        run = loop.run if fuse else _generic
        run(scenario, controller, RunConfig(time_limit=2.0))
        wheels.append(controller.wheels)
    assert wheels[0] == wheels[1] and wheels[0].left != 0.0


def _both_ways(world, method, config, observers_of=lambda: (), stop_of=lambda probe: None,
               controller_of=None):
    """The outcome and the probe's updates of a run, fused and in the generic loop."""
    results = []
    for fuse in (False, True):
        scenario = _scenario(world)
        controller = (controller_of or controller_for)(scenario.robot, method)
        probe = _Probe()
        observers = [probe, *observers_of()]
        run = loop.run if fuse else _generic
        outcome = run(scenario, controller, config, observers, stop_of(probe))
        results.append((outcome, probe.updates, controller.wheels))
    (a, ua, wa), (b, ub, wb) = results
    _same(a, b)
    assert ua == ub and wa == wb
    return a


def test_an_observer_that_retunes_the_controller_is_heard_either_way():
    class Retune:
        def on_start(self, scenario, controller, config):
            self.controller = controller

        def on_step(self, info):
            if info.iteration == 50:
                self.controller.retune({"eta": 20.0, "rho0": 1.5})
            if info.iteration == 80:
                self.controller.reset()  # the wheels' limits start from rest again

        def on_end(self, outcome):
            pass

    _both_ways("clutter", "modified", RunConfig(time_limit=4.0), lambda: [Retune()])


def test_a_ctrl_c_in_an_observers_end_leaves_the_outcome_either_way():
    class Interrupted:
        def on_start(self, *args):
            pass

        def on_step(self, info):
            pass

        def on_end(self, outcome):
            raise KeyboardInterrupt

    outcome = _both_ways("gnron", "classic", RunConfig(time_limit=1.0), lambda: [Interrupted()])
    assert outcome.status == "timeout"


def test_a_time_limit_of_ages_steps_whole_periods_either_way():
    # ceil((limit - t) / timestep) is beyond any integer: the kernel must not wrap it round.
    outcome = _both_ways("clutter", "modified", RunConfig(time_limit=1e17),
                         stop_of=lambda probe: _stop_after(probe, 100))
    assert outcome.status == "interrupted" and outcome.sim_time == pytest.approx(2.0, abs=0.03)


def test_a_state_gone_bad_without_a_warning_ends_the_run_alike(monkeypatch):
    # MuJoCo catches a bad state at the next step and warns; the loop's own finiteness check
    # is for what gets past it. Here the periods' physics itself leaves a NaN behind.
    original = loop.step_period

    def spoiled(model, data, nstep, every=False):
        original(model, data, nstep, every)
        if data.time > 1.0:
            data.qvel[0] = math.nan

    monkeypatch.setattr(loop, "step_period", spoiled)
    monkeypatch.setattr(fused, "step_period", spoiled)
    outcome = _both_ways("empty", "modified", RunConfig(time_limit=5.0))
    assert (outcome.status, outcome.detail) == ("diverged", "non-finite state")


def test_a_subclass_or_a_perception_of_its_own_takes_the_generic_loop(monkeypatch):
    from apf_mj.nav.controller import Controller

    class Halved(Controller):
        def update(self, position, yaw, goal, percept, dt):
            command = super().update(position, yaw, goal, percept, dt)
            return command._replace(wheels=type(command.wheels)(
                0.5 * command.wheels.left, 0.5 * command.wheels.right))

    def halved(robot, method):
        plain = controller_for(robot, method)
        return Halved(plain.method, plain.params, plain.drive, plain.radius, plain.heading,
                      plain.outline, plain.safety)

    calls = []
    original = fused.run_fused
    monkeypatch.setattr(fused, "run_fused", lambda *a: calls.append(1) or original(*a))
    _both_ways("clutter", "modified", RunConfig(time_limit=2.0), controller_of=halved)
    assert not calls
    # Rays read through another robot's description (another world's, here) are the
    # perception's own: the generic loop reads them so.
    scenario, elsewhere = _scenario("empty"), _scenario("gnron")
    controller = controller_for(scenario.robot, "modified")
    assert fused.fusable(controller, RangefinderPerception(scenario.robot), scenario.robot)
    assert not fused.fusable(controller, RangefinderPerception(elsewhere.robot), scenario.robot)
    loop.run(scenario, controller, RunConfig(time_limit=1.0),
             perception=RangefinderPerception(elsewhere.robot))
    assert not calls


class _Ticked:
    """An observer that takes ticks, and says which of its hooks heard each update."""

    def __init__(self) -> None:
        self.heard: list[str] = []

    def on_start(self, scenario, controller, config) -> None:
        pass

    def on_step(self, info) -> None:
        self.heard.append("step")

    def on_tick(self, tick) -> None:
        self.heard.append("tick")

    def on_end(self, outcome) -> None:
        pass


class _StepGivenAnew(_Ticked):
    def on_step(self, info) -> None:
        self.heard.append(f"own step at {info.time:.2f}")


def test_an_observer_whose_on_step_was_given_anew_hears_every_update_through_it():
    plain, subclass, instance = _Ticked(), _StepGivenAnew(), _Ticked()
    instance.on_step = lambda info: instance.heard.append("instance step")
    scenario = _scenario("clutter")
    outcome = loop.run(scenario, controller_for(scenario.robot, "modified"),
                       RunConfig(time_limit=0.5), [plain, subclass, instance])
    n = outcome.iterations
    assert n > 20 and plain.heard == ["tick"] * n
    assert subclass.heard[0] == "own step at 0.00" and len(subclass.heard) == n
    assert all(heard.startswith("own step") for heard in subclass.heard)
    assert instance.heard == ["instance step"] * n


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
def test_what_touches_beyond_the_footprint_ends_either_run_alike(case, tmp_path):
    # Parts past the footprint and contact margins widen the guard, so a contact cannot begin
    # beyond it, and the fused loop's first-update-only contact check holds for them too.
    margin = ' margin="0.3"' if "margin" in case else ""
    world = tmp_path / "wall.xml"
    world.write_text(f"""<mujoco><worldbody><geom name="floor" type="plane" size="5 5 0.05"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
      <geom name="wall"{margin} type="box" size="0.05 1.5 0.2" pos="1.5 0 0.2"/>
      </worldbody></mujoco>""")
    robot = _bumper_robot(tmp_path) if "bumper" in case else default_robot()
    outcomes = []
    for fuse in (False, True):
        scenario = load_scenario(world, robot)
        controller = controller_for(scenario.robot, "classic", None)
        controller.retune({"eta": 1e-12, "rho0": 0.05, "safety": 0.0, "stop_margin": 1e-6,
                           "brake_fraction": 100.0, "ahead_angle": 1e-6})
        run = loop.run if fuse else _generic
        outcomes.append(run(scenario, controller, RunConfig(time_limit=15.0, stuck_window=5.0)))
    _same(*outcomes)
    assert outcomes[0].status == Status.COLLISION.value
    assert outcomes[0].detail.startswith("touched wall")
    episode = loop.Episode(load_scenario(world, robot), RunConfig())
    bare = tmp_path / "bare.xml"  # the wall without its margin
    bare.write_text(world.read_text().replace(margin, ""))
    plain = loop.Episode(load_scenario(bare, default_robot()), RunConfig())
    beyond = reach_beyond_footprint(episode.scenario.model, episode.scenario.robot,
                                    episode.data)
    assert reach_beyond_footprint(plain.scenario.model, plain.scenario.robot, plain.data) == 0.0
    if "bumper" in case:
        # Its corner (0.47, 0.1) past the diffbot's footprint, a cylinder of radius 0.2.
        assert beyond == pytest.approx(math.hypot(0.47, 0.1) - 0.2, abs=1e-6)
        assert episode.guard > plain.guard + beyond
    else:
        assert beyond == 0.0 and episode.guard == pytest.approx(plain.guard + 0.3 - 0.05)
