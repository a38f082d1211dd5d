"""What the controller needs from a compiled robot, read once by name.

A robot file (``models/diffbot/diffbot.xml`` is the reference) provides:

- one root body with a free joint: the chassis, whose frame is ``base_link``;
- velocity actuators ``left_wheel`` and ``right_wheel`` with a ``ctrlrange`` [rad/s], each on a
  hinge joint whose body carries the wheel geom (its radius is the wheel radius);
- a non-colliding geom ``footprint`` (a cylinder, or a box), the outline used for clearance;
- ``rangefinder`` sensors on sites of the robot, level, fixed to the chassis
  (:mod:`apf_mj.model.ray_mounts`);
- a custom numeric ``wheel_accel_limit`` [rad/s^2];
- optionally a custom numeric ``max_yaw_rate``, the robot's own yaw-rate limit [rad/s];
- optionally custom numerics named for :class:`~apf_mj.nav.noise.NoiseParams`' fields
  (``range_noise``, ``angle_noise``, ``dropout``, ``spurious``, ``noise_seed``): the noise on
  its rangefinders' readings;
- optionally custom numerics named for :class:`~apf_mj.nav.track_params.TrackParams`' fields
  (``track_accel``, ...): the tracker's settings that suit its rays, in place of the defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from apf_mj.errors import ModelError, ParameterError, did_you_mean
from apf_mj.model.ray_mounts import check_ray_mounts
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.jit import kernel
from apf_mj.nav.noise import NoiseParams
from apf_mj.nav.params import field_names, override
from apf_mj.nav.perception import Outline
from apf_mj.nav.track_params import TrackParams

WHEELS = ("left_wheel", "right_wheel")
FOOTPRINT = "footprint"
ACCEL_LIMIT = "wheel_accel_limit"
YAW_LIMIT = "max_yaw_rate"
MAX_RAYS = 1000
"""Most rangefinders a robot may have: each is cast at every update, against every geom (3,600
ran 70 times slower than real time; 100,000 did not finish a simulated second in 300 s)."""


def _names(model: mujoco.MjModel, objtype: mujoco.mjtObj, count: int, prefix: str) -> str:
    names = [mujoco.mj_id2name(model, objtype, i) or "" for i in range(count)]
    shown = [n[len(prefix):] for n in names if n.startswith(prefix)]
    return ", ".join(shown) if shown else "none"


def _lookup(model: mujoco.MjModel, objtype: mujoco.mjtObj, count: int, prefix: str, name: str,
            kind: str) -> int:
    index = mujoco.mj_name2id(model, objtype, prefix + name)
    if index < 0:
        known = _names(model, objtype, count, prefix)
        raise ModelError(f"robot has no {kind} named {name!r}; its {kind}s: {known}")
    return index


@dataclass(frozen=True)
class Robot:
    """Indices and dimensions of the robot inside a compiled model.

    Attributes:
        prefix: Name prefix the robot's elements carry in the model.
        body: Id of the chassis (root) body.
        bodies: Ids of every body of the robot.
        geoms: Ids of every geom of the robot.
        qpos_adr: Address of the free joint in ``qpos`` (x, y, z, qw, qx, qy, qz).
        actuators: Actuator ids of the left and right wheel.
        wheel_dofs: Dof addresses of the left and right wheel joints in ``qvel``.
        drive: Wheel radius, track width and wheel limits.
        footprint: Id of the footprint geom.
        radius: Radius of the circle the robot fits in, from the footprint [m].
        half_width: Half the footprint's width across the wheels (its y extent) [m].
        outline: The footprint as an outline centred on ``base_link``: a rectangle (box) or a
            circle (cylinder).
        ray_sensors: Sensor ids of the rangefinders, sorted by bearing.
        ray_adr: Their addresses in ``sensordata``.
        ray_sites: The sites they are mounted on.
        ray_bearings: Bearing of each ray in ``base_link`` [rad], in (-pi, pi].
        ray_cutoff: Cutoff of each ray, inf where none is set [m].
        ray_origin: Mean position of the ray sites in ``base_link`` (the scan's frame) [m].
        ray_spacing: Angle between neighbouring rays [rad].
        ray_circular: Whether the rays close a full ring.
        max_yaw_rate: The robot's yaw-rate limit, from its ``max_yaw_rate`` numeric; inf where
            the file sets none [rad/s].
        noise: The noise on its rangefinders' readings, from its numerics of that name;
            none where the file sets none.
        tracking: The tracker's settings for its rays, from its numerics of that name; the
            defaults where the file sets none.
    """

    prefix: str
    body: int
    bodies: np.ndarray
    geoms: np.ndarray
    qpos_adr: int
    actuators: tuple[int, int]
    wheel_dofs: tuple[int, int]
    drive: DiffDrive
    footprint: int
    radius: float
    half_width: float
    outline: Outline
    ray_sensors: np.ndarray
    ray_adr: np.ndarray
    ray_sites: np.ndarray
    ray_bearings: np.ndarray
    ray_cutoff: np.ndarray
    ray_origin: np.ndarray
    ray_spacing: float
    ray_circular: bool
    max_yaw_rate: float = math.inf
    noise: NoiseParams = NoiseParams()
    tracking: TrackParams = TrackParams()

    @property
    def ray_count(self) -> int:
        """Number of rangefinders."""
        return len(self.ray_sensors)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, prefix: str = "") -> Robot:
        """Read the robot whose element names start with ``prefix``.

        Raises:
            ModelError: A required part is missing or unusable; the message lists what exists.
        """
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)

        actuators = tuple(
            _lookup(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu, prefix, n, "actuator")
            for n in WHEELS
        )
        joints = []
        for name, act in zip(WHEELS, actuators, strict=True):
            if int(model.actuator_trntype[act]) != mujoco.mjtTrn.mjTRN_JOINT:
                raise ModelError(f"robot actuator {name!r} must drive a joint")
            joint = int(model.actuator_trnid[act, 0])
            if int(model.jnt_type[joint]) != mujoco.mjtJoint.mjJNT_HINGE:
                raise ModelError(f"robot actuator {name!r} must drive a hinge joint")
            if not model.actuator_ctrllimited[act]:
                raise ModelError(f"robot actuator {name!r} needs a ctrlrange [rad/s]")
            if not _is_velocity(model, act):
                raise ModelError(f"robot actuator {name!r} must be a velocity actuator "
                                 "(<velocity kv=...>): its control is a wheel speed [rad/s], "
                                 "not a torque or a position")
            joints.append(joint)

        wheel_bodies = [int(model.jnt_bodyid[j]) for j in joints]
        body = int(model.body_rootid[wheel_bodies[0]])
        if int(model.body_rootid[wheel_bodies[1]]) != body:
            raise ModelError("robot wheels must belong to one robot")
        free = [j for j in range(model.njnt) if int(model.jnt_bodyid[j]) == body]
        if not free or int(model.jnt_type[free[0]]) != mujoco.mjtJoint.mjJNT_FREE:
            raise ModelError("robot root body needs a free joint")
        bodies = np.flatnonzero(model.body_rootid == body)
        geoms = np.flatnonzero(np.isin(model.geom_bodyid, bodies))

        chassis_pos = data.xpos[body].copy()
        chassis_rot = data.xmat[body].reshape(3, 3).copy()

        def in_base(point: np.ndarray) -> np.ndarray:
            return chassis_rot.T @ (point - chassis_pos)

        radii = [_wheel_radius(model, b, n) for b, n in zip(wheel_bodies, WHEELS, strict=True)]
        left_y, right_y = (in_base(data.xpos[b])[1] for b in wheel_bodies)
        max_speed = min(float(np.min(np.abs(model.actuator_ctrlrange[a]))) for a in actuators)
        accel_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + ACCEL_LIMIT)
        if accel_id < 0:
            raise ModelError(f"robot has no custom numeric {ACCEL_LIMIT!r} [rad/s^2]")
        accel = _one_number(model, accel_id, ACCEL_LIMIT)
        if not (math.isfinite(accel) and accel > 0):
            raise ModelError(f"robot custom numeric {ACCEL_LIMIT!r} must be a finite number "
                             f"> 0 [rad/s^2], got {accel:g}")
        if joints[0] == joints[1]:
            raise ModelError(f"robot actuators {WHEELS[0]!r} and {WHEELS[1]!r} both drive "
                             f"joint {model.joint(joints[0]).name.removeprefix(prefix)!r}; each "
                             "drives its own wheel")
        try:
            drive = DiffDrive(
                wheel_radius=float(np.mean(radii)),
                track_width=float(abs(left_y - right_y)),
                max_wheel_speed=max_speed,
                max_wheel_accel=accel,
            )
        except ParameterError as exc:  # wheels at one place, a ctrlrange of "0 20"
            hint = {"track_width": "the wheels' distance across the robot",
                    "max_wheel_speed": "the smaller end of the wheels' ctrlrange, which "
                                       "must run from below 0 to above it"}.get(
                exc.parameter or "", "read from the wheels")
            raise ModelError(f"robot wheels: {exc} ({hint})") from None

        footprint = _lookup(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom, prefix, FOOTPRINT, "geom")
        _check_footprint(model, data, footprint, body, chassis_rot)
        radius = _footprint_radius(model, footprint)
        half_width = _footprint_half_width(model, footprint)

        sensors = [
            s for s in range(model.nsensor)
            if int(model.sensor_type[s]) == mujoco.mjtSensor.mjSENS_RANGEFINDER
            and int(model.sensor_objtype[s]) == mujoco.mjtObj.mjOBJ_SITE
            and int(model.site_bodyid[model.sensor_objid[s]]) in set(bodies.tolist())
        ]
        if not sensors:
            raise ModelError("robot has no rangefinder sensors on its sites")
        if len(sensors) > MAX_RAYS:
            from apf_mj.model.mjcf_files import too_many_rays

            raise ModelError(f"robot has {too_many_rays(len(sensors), MAX_RAYS)}")
        sites = np.array([int(model.sensor_objid[s]) for s in sensors])
        axes = np.array([in_base(data.site_xpos[s] + data.site_xmat[s].reshape(3, 3)[:, 2])
                         - in_base(data.site_xpos[s]) for s in sites])
        check_ray_mounts(model, sensors, body, axes, prefix)
        bearings = np.arctan2(axes[:, 1], axes[:, 0])
        order = np.argsort(bearings, kind="stable")
        bearings = bearings[order]
        gaps = np.diff(np.r_[bearings, bearings[0] + 2 * math.pi])
        spacing = float(np.median(gaps)) if len(gaps) > 1 else 2 * math.pi
        circular = len(bearings) > 2 and float(gaps[-1]) <= 1.5 * spacing
        cutoff = np.array([float(model.sensor_cutoff[sensors[i]]) for i in order])
        cutoff[cutoff <= 0] = np.inf

        _check_numerics(model, prefix)
        return cls(
            prefix=prefix,
            body=body,
            bodies=bodies,
            geoms=geoms,
            qpos_adr=int(model.jnt_qposadr[free[0]]),
            actuators=(actuators[0], actuators[1]),
            wheel_dofs=(int(model.jnt_dofadr[joints[0]]), int(model.jnt_dofadr[joints[1]])),
            drive=drive,
            footprint=footprint,
            radius=radius,
            half_width=half_width,
            outline=_footprint_outline(model, footprint, radius),
            ray_sensors=np.array(sensors)[order],
            ray_adr=np.array([int(model.sensor_adr[sensors[i]]) for i in order]),
            ray_sites=sites[order],
            ray_bearings=bearings,
            ray_cutoff=cutoff,
            ray_origin=np.mean([in_base(data.site_xpos[s]) for s in sites], axis=0),
            ray_spacing=spacing,
            ray_circular=circular,
            max_yaw_rate=_optional_numeric(model, prefix, YAW_LIMIT, math.inf),
            noise=_settings(model, prefix, NoiseParams(), "noise"),
            tracking=_settings(model, prefix, TrackParams(), "tracker", run_only=("track",)),
        )

    def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, float]:
        """Position (x, y) [m] and yaw [rad] of ``base_link`` in the world."""
        x, y, yaw = base_pose(data.qpos, self.qpos_adr)
        return np.array([x, y]), yaw


@kernel
def base_pose(qpos: np.ndarray, adr: int) -> tuple[float, float, float]:
    """Position x, y [m] and yaw [rad] of the body of the free joint at ``adr`` in ``qpos``.

    The joint's ``qpos`` is (x, y, z, qw, qx, qy, qz); the yaw is the quaternion's rotation
    about the world's z axis.
    """
    w, x, y, z = qpos[adr + 3], qpos[adr + 4], qpos[adr + 5], qpos[adr + 6]
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return qpos[adr], qpos[adr + 1], yaw


def _one_number(model: mujoco.MjModel, index: int, name: str) -> float:
    """The value of the custom numeric ``index`` (``name``), which must hold one number.

    Raises:
        ModelError: It holds more (``data="0.5 0.5"``: the rest would be ignored).
    """
    size = int(model.numeric_size[index])
    if size != 1:
        raise ModelError(f"robot custom numeric {name!r} must hold one number, it holds {size}")
    return float(model.numeric_data[model.numeric_adr[index]])


def _optional_numeric(model: mujoco.MjModel, prefix: str, name: str, default: float) -> float:
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + name)
    if index < 0:
        return default
    value = _one_number(model, index, name)
    if not value > 0:
        raise ModelError(f"robot numeric {name!r} must be positive, not {value:g}")
    return value


def _check_numerics(model: mujoco.MjModel, prefix: str) -> None:
    """A ModelError where a robot numeric's name is a near miss of one read here.

    A numeric of another name (data of the user's own) is left be; one like ``track_acel``
    would otherwise be dropped without a word.
    """
    known = [ACCEL_LIMIT, YAW_LIMIT, *field_names(NoiseParams()), *field_names(TrackParams())]
    for index in range(model.nnumeric):
        full = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, index) or ""
        name = full.removeprefix(prefix)
        if not full.startswith(prefix) or name in known:  # the world's own, or one read here
            continue
        close = did_you_mean(name, known)
        if close:
            raise ModelError(f"robot custom numeric {name!r} is not one apf-mj reads{close}")


def _settings(model: mujoco.MjModel, prefix: str, defaults: Any, what: str,
              run_only: tuple[str, ...] = ()) -> Any:
    """``defaults`` (a frozen dataclass) with each field a custom numeric of its name gives.

    Raises:
        ModelError: A numeric holds more than one number, or a value the settings refuse
            (a whole number's field given 1.5, a negative noise), or names a field in
            ``run_only``, which the world decides for each run; it names ``what``.
    """
    values: dict[str, float] = {}
    for name in field_names(defaults):
        index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + name)
        if index < 0:
            continue
        if name in run_only:
            raise ModelError(f"robot {what} numerics: {name} is a run's setting, which the "
                             f"world decides unless the run gives it (--set {name}=...), "
                             "not a robot file's; drop the numeric")
        values[name] = _one_number(model, index, name)
    try:
        return override([defaults], values, text=False)[0]
    except (ParameterError, TypeError) as exc:
        raise ModelError(f"robot {what} numerics: {exc}") from None


def _is_velocity(model: mujoco.MjModel, act: int) -> bool:
    """Whether an actuator is MuJoCo's ``<velocity>``: force = kv (ctrl - joint speed)."""
    gain, bias = model.actuator_gainprm[act], model.actuator_biasprm[act]
    return (int(model.actuator_gaintype[act]) == mujoco.mjtGain.mjGAIN_FIXED
            and int(model.actuator_biastype[act]) == mujoco.mjtBias.mjBIAS_AFFINE
            and bias[0] == 0 and bias[1] == 0 and gain[0] > 0 and bias[2] == -gain[0])


def _wheel_radius(model: mujoco.MjModel, body: int, name: str) -> float:
    round_types = (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_SPHERE,
                   mujoco.mjtGeom.mjGEOM_ELLIPSOID)
    for g in np.flatnonzero(model.geom_bodyid == body):
        if int(model.geom_type[g]) in round_types and (model.geom_contype[g] or
                                                       model.geom_conaffinity[g]):
            return float(model.geom_size[g, 0])
    raise ModelError(f"robot wheel {name!r} has no colliding cylinder or sphere geom")


def _footprint_radius(model: mujoco.MjModel, geom: int) -> float:
    size = model.geom_size[geom]
    offset = float(np.linalg.norm(model.geom_pos[geom, :2]))
    kind = int(model.geom_type[geom])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return offset + float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return offset + float(math.hypot(size[0], size[1]))
    raise ModelError("robot footprint geom must be a cylinder or a box")


def _check_footprint(model: mujoco.MjModel, data: mujoco.MjData, geom: int, body: int,
                     chassis_rot: np.ndarray) -> None:
    """Refuse a footprint its outline would misstate (the outline is in the chassis' frame).

    It must be on the chassis (the body of the free joint), stand upright, and if a box, have
    its sides along the chassis' x and y and its centre over the chassis' origin.

    Raises:
        ModelError: It does not; the message says how.
    """
    if int(model.geom_bodyid[geom]) != body:
        raise ModelError(f"robot footprint geom must be on the chassis body "
                         f"{model.body(body).name!r} (the one with the free joint), not on "
                         f"{model.body(int(model.geom_bodyid[geom])).name!r}")
    turn = np.abs(chassis_rot.T @ data.geom_xmat[geom].reshape(3, 3))
    if int(model.geom_type[geom]) != mujoco.mjtGeom.mjGEOM_BOX:
        if turn[2, 2] < 1.0 - 1e-6:
            raise ModelError("robot footprint cylinder must stand upright (its axis along the "
                             "chassis' z)")
        return
    if not np.allclose(turn, np.eye(3), atol=1e-6):
        raise ModelError("robot footprint box must have its sides along the chassis' x, y and z "
                         "(not turned or tilted)")
    offset = model.geom_pos[geom, :2]
    if np.abs(offset).max() > 1e-6:
        raise ModelError(f"robot footprint box must be centred over the chassis' origin (pos "
                         f"x, y = 0), got {offset[0]:g}, {offset[1]:g}")


def _footprint_half_width(model: mujoco.MjModel, geom: int) -> float:
    size = model.geom_size[geom]
    offset = abs(float(model.geom_pos[geom, 1]))
    if int(model.geom_type[geom]) == mujoco.mjtGeom.mjGEOM_BOX:
        return offset + float(size[1])
    return offset + float(size[0])


def _footprint_outline(model: mujoco.MjModel, geom: int, radius: float) -> Outline:
    size = model.geom_size[geom]
    if int(model.geom_type[geom]) == mujoco.mjtGeom.mjGEOM_BOX:
        return Outline(float(size[0]), float(size[1]), True)
    return Outline.circle(radius)


def footprint_height(model: mujoco.MjModel, robot: Robot) -> float:
    """The height of the robot's footprint geom, a cylinder or a box [m]."""
    size = model.geom_size[robot.footprint]
    if int(model.geom_type[robot.footprint]) == mujoco.mjtGeom.mjGEOM_BOX:
        return 2.0 * float(size[2])
    return 2.0 * float(size[1])


def reach_beyond_footprint(model: mujoco.MjModel, robot: Robot, data: mujoco.MjData) -> float:
    """How far [m] the robot's colliding geoms reach past its footprint, in the plane.

    Each geom's extent along the footprint's own x and y axes (its support function: exact for
    boxes, cylinders, capsules, spheres and ellipsoids, the bounding sphere for the rest) makes a
    rectangle; the farthest of its corners from the footprint (a box or a cylinder) is how far
    that geom reaches, in ``data``'s pose. 0 when every geom lies within the footprint.
    """
    fp = robot.footprint
    centre, frame = data.geom_xpos[fp], data.geom_xmat[fp].reshape(3, 3)
    box, size = int(model.geom_type[fp]) == mujoco.mjtGeom.mjGEOM_BOX, model.geom_size[fp]
    reach = 0.0
    for g in (int(g) for g in robot.geoms):
        if g == fp or (model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0):
            continue
        x, y, _ = frame.T @ (data.geom_xpos[g] - centre)
        axes = frame.T @ data.geom_xmat[g].reshape(3, 3)  # the geom's axes in the footprint's
        ex, ey = (_support(model, g, axes[k]) for k in range(2))
        for cx in (x - ex, x + ex):
            for cy in (y - ey, y + ey):
                out = (math.hypot(max(abs(cx) - size[0], 0.0), max(abs(cy) - size[1], 0.0))
                       if box else math.hypot(cx, cy) - size[0])
                reach = max(reach, out)
    return reach


def _support(model: mujoco.MjModel, geom: int, direction: np.ndarray) -> float:
    """How far geom ``geom`` reaches from its centre along ``direction`` (unit, in its axes)."""
    kind, size = int(model.geom_type[geom]), model.geom_size[geom]
    u = np.abs(direction)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(u @ size)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return float(size[1] * u[2] + size[0] * math.sqrt(max(1.0 - u[2] * u[2], 0.0)))
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(size[1] * u[2] + size[0])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return float(math.sqrt(float((size * u) @ (size * u))))
    return float(model.geom_rbound[geom])


def robot_root(spec: mujoco.MjSpec) -> Any:
    """The one body at the top of a robot file's worldbody: the robot, attached to a world.

    Raises:
        ModelError: There is no body there, or more than one: only the first would be
            attached, and the others (their actuators, sensors) left out without a word.
    """
    bodies = list(spec.worldbody.bodies)
    if not bodies:
        raise ModelError("has no body")
    if len(bodies) > 1:
        names = ", ".join(repr(b.name) if b.name else "(unnamed)" for b in bodies)
        raise ModelError(f"{len(bodies)} bodies at its top level ({names}); a robot is one "
                         "body, its root, with every other part inside it")
    return bodies[0]


def world_hint(model: mujoco.MjModel) -> str:
    """``; it is a world file (...), not a robot`` for a compiled robot file that is a world.

    A file with no actuators and a floor plane, a ``start`` or ``goal`` site or robot texts is
    taken for a world given where a robot was wanted; anything else gets no hint (``""``).
    """
    if model.nu:
        return ""
    signs = []
    if np.any(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE):
        signs.append("a floor plane")
    sites = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in range(model.nsite)}
    signs += [f"a {name!r} site" for name in ("start", "goal") if name in sites]
    from apf_mj.model.fleet_spec import fleet_names  # it imports this module, by world.py

    if fleet_names(model):
        signs.append("robot texts")
    if not signs:
        return ""
    return f"; it is a world file ({', '.join(signs)}), not a robot"
