"""A pipe network and the PIRATE in one MuJoCo model (thesis §2.9's simulator, rebuilt here).

:func:`build_world` composes :mod:`piratenav.pipes.collision` (the inner wall as thin boxes) and
:mod:`piratenav.robot.model` in one ``MjSpec`` and compiles it. The model is rebuilt per episode
when the network changes (a 10-element network takes ~15–25 ms on one core).

Contacts: pipe boxes and robot geoms carry complementary contype/conaffinity bits, so only
robot–pipe contacts are ever computed. Options: real gravity, dt 0.002 s, elliptic friction
cones, Newton solver, ``implicitfast`` integration.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Iterator, Literal, Sequence

import mujoco
import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.elements import reference_perpendicular
from piratenav.pipes.collision import GeometryConfig, network_piece_arrays
from piratenav.pipes.network import PipeNetwork
from piratenav.robot import names as N
from piratenav.robot.model import (
    PIPE_CONAFFINITY,
    PIPE_CONTYPE,
    Half,
    RobotConfig,
    add_robot,
    clamp_targets,
    default_disabled_groups,
    posture_frame,
    station_offsets,
)

Posture = Literal["fit", "straight"]
#: "start" (the network's start port) or (element index, arclength s of the robot's middle
#: along the element's centreline from port 0, roll angle in rad).
Start = Literal["start"] | tuple[int, float, float]

#: Simulation timestep (s): 25 physics steps per 20 Hz control step. Stable in trials at
#: 0.002–0.01; 0.002 keeps penetration low (~0.2 mm, against ~0.3 mm at 0.0025 s, which also
#: passes the scripted table).
TIMESTEP = 0.002
#: Wheel 0 sits this far (m) inside the start port's opening, beyond its own radius.
START_MARGIN = 0.01
_FIT_TOLERANCE = 1e-3
#: Geom group of the pipe boxes (robot geoms are in group 0).
PIPE_GROUP = 1


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _mat_quat(mat: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat, dtype=float).ravel())
    return q


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


@dataclass(frozen=True)
class WindowConfig:
    """Simulate only the pipe near the robot: the collision pieces that come within ``radius`` of
    the robot's middle (:func:`window_pieces`), and the model is rebuilt around the robot (state
    carried over) once the middle has moved ``shift`` from where the window was centred.

    MuJoCo updates every static geom each step, so a 50-element network steps about twice as
    slowly as the ten elements around the robot; with a window the cost of a step no longer
    grows with the network. ``radius − shift`` must exceed half the robot's length.
    """

    radius: float = 0.8
    shift: float = 0.3

    def __post_init__(self) -> None:
        if not (0.0 < self.shift < self.radius):
            raise InputError("window", f"need 0 < shift < radius, got shift {self.shift}, radius {self.radius}")


@dataclass(frozen=True)
class Placement:
    """Where the robot starts: free-joint qpos (7,), the six joint angles, the pipe's diameter
    there and its frame (axis, wall-B direction)."""

    root_qpos: np.ndarray
    joints: dict[str, float]
    diameter: float
    axis: np.ndarray
    up: np.ndarray


def place_robot(network: PipeNetwork, config: RobotConfig, start: Start = "start",
                roll: float = 0.0, posture: Posture = "fit") -> Placement:
    """Place the robot straight (or in its clamp fit) in a straight run of ``network``.

    ``start="start"``: wheel 0 just inside the start port, pointing into the network, bending
    plane rolled by ``roll`` from the reference perpendicular of the pipe axis (up for a
    horizontal pipe: roll 0 puts wheels 1 and 4 on the top wall). ``(element, s, roll)``: the
    roll joint at arclength ``s`` of a straight or reducer ``element``, facing port 1.
    Raises :class:`InputError` if a wheel would not fit inside the pipe there.
    """
    if isinstance(start, str):
        if start != "start":
            raise InputError("start", f"must be 'start' or (element, s, roll), got {start!r}")
        port = network.start_port
        axis = -port.dir
        origin = port.pos
        diameter = port.diameter
    else:
        try:
            index, s, roll = int(start[0]), float(start[1]), float(start[2])
        except (TypeError, ValueError, IndexError):
            raise InputError("start", f"must be 'start' or (element, s, roll), got {start!r}"
                             ) from None
        if not 0 <= index < len(network.elements):
            raise InputError("start", f"no element {index}")
        element = network.elements[index]
        if element.kind not in ("straight", "reducer"):
            raise InputError("start", f"element {index} is a {element.kind}; start in a straight")
        axis = element.axis
        origin = element.ports[0].pos
        diameter = min(p.diameter for p in element.ports)
    ref = reference_perpendicular(axis)
    up = math.cos(roll) * ref + math.sin(roll) * np.cross(axis, ref)
    side = np.cross(up, axis)
    frame = np.column_stack([axis, side, up])  # pipe frame: x axis, y side, z towards wall B
    w0, pitch, joints = posture_frame(config, diameter, posture)
    stations = station_offsets(config, pitch, joints) + w0
    if isinstance(start, str):
        shift = config.wheel_radius + START_MARGIN
    else:
        shift = s - stations[3, 0]  # the roll joint at s
    stations[:, 0] += shift
    world_pts = origin + stations @ frame.T
    pitch_quat = np.array([math.cos(-pitch / 2), 0.0, math.sin(-pitch / 2), 0.0])  # about −y
    quat = _quat_mul(_mat_quat(frame), pitch_quat)
    _check_fit(network, world_pts[:7], diameter / 2.0 - config.wheel_radius)  # wheels, roll
    return Placement(np.concatenate([world_pts[0], quat]), joints, float(diameter), axis, up)


def _check_fit(network: PipeNetwork, stations: np.ndarray, reach: float) -> None:
    """Every station (wheel centres, roll joint) within ``reach`` of some centreline."""
    for k, p in enumerate(stations):
        loc = network.locate(p)
        radius = _diameter_at(network, loc.element) / 2.0
        if loc.distance > reach + _FIT_TOLERANCE or loc.distance > radius:
            raise InputError("start", f"the robot does not fit there: station {k} at "
                             f"{np.round(p, 4).tolist()} is {loc.distance:.4f} m off the "
                             f"centreline of element {loc.element}")


def _diameter_at(network: PipeNetwork, index: int) -> float:
    return max(p.diameter for p in network.elements[index].ports)


# ---- the world -----------------------------------------------------------------------------


@dataclass(eq=False)
class World:
    """A compiled model of one network with the robot, its data, and name → id maps.

    ``ctrl`` layout (:data:`~piratenav.robot.names.ACTUATORS`): ``[0:6]`` servo targets of
    :data:`~piratenav.robot.names.JOINTS` (rad), ``[6:12]`` wheel speeds (rad/s, positive =
    forward in the standard clamp), ``[12:14]`` apex velocities (rad/s; only in velocity mode).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    network: PipeNetwork
    robot: RobotConfig
    placement: Placement
    posture: Posture
    bodies: dict[str, int]
    joints: dict[str, int]
    actuators: dict[str, int]
    geoms: dict[str, int]
    sites: dict[str, int]
    cameras: dict[str, int]
    #: First pipe geom id and their count; ``pipe_elements[i]`` is the element of geom
    #: ``pipe_geom_start + i``.
    pipe_geom_start: int
    pipe_elements: np.ndarray
    #: Ids of every robot geom (sections and wheels).
    robot_geoms: np.ndarray
    #: Build timings (ms): geometry, spec, compile, data.
    timings: dict[str, float] = field(default_factory=dict)
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    #: Simulate only the pipe near the robot (None: the whole network).
    window: WindowConfig | None = None
    #: Where the current window is centred, and how many times the model was rebuilt; holders
    #: of ``model``/``data`` (a renderer) compare ``generation`` to know they must refresh.
    window_centre: np.ndarray | None = None
    generation: int = 0
    #: Called with the world after every rebuild (re-apply runtime model edits, e.g. domain
    #: randomisation).
    on_rebuild: list = field(default_factory=list)

    # ---- index helpers -------------------------------------------------------------------
    @property
    def joint_qpos(self) -> np.ndarray:
        """qpos addresses of the six actuated joints (:data:`~piratenav.robot.names.JOINTS`)."""
        return self.model.jnt_qposadr[[self.joints[j] for j in N.JOINTS]]

    @property
    def joint_dof(self) -> np.ndarray:
        return self.model.jnt_dofadr[[self.joints[j] for j in N.JOINTS]]

    @property
    def wheel_dof(self) -> np.ndarray:
        return self.model.jnt_dofadr[[self.joints[w] for w in N.WHEELS]]

    @property
    def wheel_qpos(self) -> np.ndarray:
        """qpos addresses of the six wheel joints (their spin angles)."""
        return self.model.jnt_qposadr[[self.joints[w] for w in N.WHEELS]]

    @property
    def wheel_bodies(self) -> np.ndarray:
        return np.array([self.bodies[w] for w in N.WHEELS])

    @property
    def wheel_geoms(self) -> np.ndarray:
        return np.array([self.geoms[w] for w in N.WHEELS])

    @property
    def pipe_geoms(self) -> range:
        return range(self.pipe_geom_start, self.pipe_geom_start + len(self.pipe_elements))

    @property
    def diameter(self) -> float:
        """Inner diameter of the pipe where the robot was placed (m)."""
        return self.placement.diameter

    # ---- stepping --------------------------------------------------------------------------
    def step(self, ctrl: np.ndarray | Sequence[float] | None = None, n: int = 1) -> None:
        """Set ``ctrl`` (14,) if given (MuJoCo clips it to each ctrlrange); step ``n`` times,
        then move the window along with the robot (when windowed). Every physics step of the
        project goes through here (or :meth:`physics` when the window is kept by hand)."""
        if ctrl is not None:
            self.data.ctrl[:] = ctrl
        self.physics(n)
        if self.window is not None:
            self.follow_robot()

    def physics(self, n: int = 1) -> None:
        """``n`` raw physics steps of the current model, leaving the window where it is (the
        bench times these alone; call :meth:`follow_robot` after)."""
        if n > 0:
            mujoco.mj_step(self.model, self.data, nstep=n)

    def follow_robot(self) -> bool:
        """Rebuild the windowed model around the robot when it has moved far enough (see
        :class:`WindowConfig`); True when it did."""
        assert self.window is not None and self.window_centre is not None
        middle = self.data.site_xpos[self.sites[N.MIDDLE_SITE]]
        if math.dist(middle, self.window_centre) < self.window.shift:
            return False
        self.rebuild(middle.copy())
        return True

    def rebuild(self, centre: np.ndarray | None = None) -> None:
        """Compile the model again (around ``centre`` when windowed) and carry the whole state
        over: time, qpos, qvel, actuator activations, controls, warm start, actuator modes, and
        the robot's parameters a run may have changed (friction, masses, inertias, actuator
        gains: domain randomisation)."""
        old_m, old_d = self.model, self.data
        if centre is None:
            centre = old_d.site_xpos[self.sites[N.MIDDLE_SITE]].copy()
        root = old_d.qpos[:7].copy()
        model, data, first, elements, _ = _compile(self.network, self.robot, self.geometry,
                                                   old_m.opt.timestep, root, self.window, centre)
        robot_geoms = _robot_geoms(model)
        _carry_robot_parameters(old_m, self.robot_geoms, model, robot_geoms, data)
        data.time = old_d.time
        data.qpos[:] = old_d.qpos
        data.qvel[:] = old_d.qvel
        data.act[:] = old_d.act
        data.ctrl[:] = old_d.ctrl
        data.qacc_warmstart[:] = old_d.qacc_warmstart
        model.opt.disableactuator = old_m.opt.disableactuator
        self.model, self.data = model, data
        self.pipe_geom_start, self.pipe_elements = first, np.asarray(elements)
        self.geoms = {n: model.geom(n).id for n in N.SECTIONS + N.WHEELS}
        self.robot_geoms = robot_geoms
        self.window_centre = centre
        self.generation += 1
        for hook in self.on_rebuild:
            hook(self)
        mujoco.mj_forward(model, data)

    def set_servo_targets(self, targets: dict[str, float] | Sequence[float]) -> None:
        """Servo targets by joint name, or all six in :data:`~piratenav.robot.names.JOINTS`
        order."""
        if isinstance(targets, dict):
            for j, v in targets.items():
                self.data.ctrl[self.actuators[f"{j}_servo"]] = v
        else:
            self.data.ctrl[N.SERVO_CTRL] = targets

    def set_wheel_speeds(self, speeds: float | Sequence[float]) -> None:
        """Wheel speeds (rad/s): one for all six, or six values back → front."""
        self.data.ctrl[N.WHEEL_CTRL] = speeds

    def set_clamp_mode(self, joint: str = N.CLAMP_JOINT,
                       mode: Literal["position", "velocity"] = "velocity") -> None:
        """Drive an apex joint by its position servo or by its velocity actuator (§4.2's forced
        clamping: a constant velocity towards the clamp keeps the V pressed at the force limit)."""
        if joint not in N.ACTUATOR_GROUPS:
            raise InputError("joint", f"only {', '.join(N.APEX_JOINTS)} have a velocity mode")
        servo_group, vel_group = N.ACTUATOR_GROUPS[joint]
        bits = int(self.model.opt.disableactuator)
        on, off = (servo_group, vel_group) if mode == "position" else (vel_group, servo_group)
        if mode not in ("position", "velocity"):
            raise InputError("mode", f"must be 'position' or 'velocity', got {mode!r}")
        bits = (bits & ~(1 << on)) | (1 << off)
        self.model.opt.disableactuator = bits

    def clamp_mode(self, joint: str = N.CLAMP_JOINT) -> str:
        servo_group, _ = N.ACTUATOR_GROUPS[joint]
        return "velocity" if int(self.model.opt.disableactuator) >> servo_group & 1 else "position"

    # ---- clamping ------------------------------------------------------------------------
    def clamp_targets(self, half: Half = "both", diameter: float | None = None) -> np.ndarray:
        """Servo targets (6,) that clamp ``half`` in a straight pipe of ``diameter`` (default:
        where the robot was placed); the other half keeps its current targets."""
        targets = clamp_targets(self.robot, diameter or self.diameter, half)
        out = self.data.ctrl[N.SERVO_CTRL].copy()
        keep = {"back": (N.BEND_1, N.BEND_2), "front": (N.BEND_3, N.BEND_4, N.BEND_5)}
        names = N.JOINTS if half == "both" else keep[half]
        for k, j in enumerate(N.JOINTS):
            if j in names:
                out[k] = targets[j]
        return out

    def clamp(self, half: Half = "both", duration: float | None = None, settle: float = 0.2,
              diameter: float | None = None) -> None:
        """Ramp the servo targets to :meth:`clamp_targets` over ``duration`` (default
        ``robot.clamp_ramp``), stepping the simulation, then hold ``settle`` seconds."""
        goal = self.clamp_targets(half, diameter)
        begin = self.data.ctrl[N.SERVO_CTRL].copy()
        dt = self.model.opt.timestep
        steps = max(1, int(round((self.robot.clamp_ramp if duration is None else duration) / dt)))
        for i in range(1, steps + 1):
            self.data.ctrl[N.SERVO_CTRL] = begin + (goal - begin) * (i / steps)
            self.step()
        self.step(n=int(round(settle / dt)))

    def clamping_distance(self, half: Literal["back", "front"] = "back") -> float:
        """§4.2: ‖p0 − p2‖ (back) or ‖p3 − p5‖ (front); the smaller, the tighter the
        clamp."""
        p = self.wheel_positions()
        return float(np.linalg.norm(p[0] - p[2]) if half == "back" else np.linalg.norm(p[3] - p[5]))

    # ---- state -----------------------------------------------------------------------------
    def joint_angles(self) -> np.ndarray:
        """Angles (6,) of :data:`~piratenav.robot.names.JOINTS`."""
        return self.data.qpos[self.joint_qpos].copy()

    def wheel_positions(self) -> np.ndarray:
        """World positions (6, 3) of the wheel centres, back → front (§4.2's p^0 … p^5)."""
        return self.data.xpos[self.wheel_bodies].copy()

    def root_position(self) -> np.ndarray:
        """World position of the root body (section 0's frame, at wheel 0's centre)."""
        return self.data.xpos[self.bodies[N.ROOT_BODY]].copy()

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, forward, up) of :data:`~piratenav.robot.names.CAMERA` in the world, the
        inputs of :meth:`piratenav.sim.camera.DepthCamera.render`."""
        cam = self.cameras[N.CAMERA]
        mat = self.data.cam_xmat[cam].reshape(3, 3)
        return self.data.cam_xpos[cam].copy(), -mat[:, 2].copy(), mat[:, 1].copy()

    def _wheel_contacts(self) -> Iterator[tuple[int, Any, int]]:
        """(contact index, contact, wheel 0–5) of every contact of a wheel."""
        wheel_index = {int(g): k for k, g in enumerate(self.wheel_geoms)}
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            k = wheel_index.get(int(c.geom1), wheel_index.get(int(c.geom2)))
            if k is not None:
                yield i, c, k

    def wheel_contact_forces(self) -> np.ndarray:
        """Total normal force (N) of each wheel's contacts with the pipe (6,)."""
        out = np.zeros(6)
        f6 = np.zeros(6)
        for i, _, k in self._wheel_contacts():
            mujoco.mj_contactForce(self.model, self.data, i, f6)
            out[k] += f6[0]
        return out

    def wheel_contact_sides(self) -> np.ndarray:
        """For each wheel in contact, the sign of its contact's offset along the robot's local
        z at that wheel (−1 wall A, +1 wall B, 0 no contact) (6,)."""
        out = np.zeros(6)
        d = self.data
        for _, c, k in self._wheel_contacts():
            body = self.wheel_bodies[k]
            section = self.model.body_parentid[body]  # the wheel itself spins about y
            z = d.xmat[section].reshape(3, 3)[:, 2]
            out[k] = np.sign(np.dot(c.pos - d.xpos[body], z))
        return out

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far, by name (empty when healthy)."""
        return {mujoco.mjtWarning(i).name: int(w.number)
                for i, w in enumerate(self.data.warning) if w.number}

    def reset_robot(self, start: Start = "start", roll: float = 0.0, posture: Posture | None = None,
                    clamp: bool = True) -> None:
        """Reset time and the whole state, and place the robot again (see :func:`place_robot`).
        ``clamp``: servo targets at the clamp (fit posture only), otherwise at the posture."""
        posture = posture or self.posture
        placement = place_robot(self.network, self.robot, start, roll, posture)
        self.placement, self.posture = placement, posture
        if self.window is not None:
            self.rebuild(placement.root_qpos[:3] + 0.5 * self.robot.length * placement.axis)
        _apply_placement(self, clamp)


def _apply_placement(world: World, clamp: bool) -> None:
    m, d, p = world.model, world.data, world.placement
    mujoco.mj_resetData(m, d)
    m.opt.disableactuator = default_disabled_groups()
    d.qpos[world.model.jnt_qposadr[world.joints[N.FREE_JOINT]]:][:7] = p.root_qpos
    for k, j in enumerate(N.JOINTS):
        d.qpos[m.jnt_qposadr[world.joints[j]]] = p.joints[j]
        d.ctrl[k] = p.joints[j]
    if clamp and world.posture == "fit":
        d.ctrl[N.SERVO_CTRL] = world.clamp_targets("both")
    mujoco.mj_forward(m, d)


def build_world(network: PipeNetwork, robot: RobotConfig | None = None, *, start: Start = "start",
                roll: float = 0.0, posture: Posture = "fit", clamp: bool = True,
                geometry: GeometryConfig | None = None, timestep: float = TIMESTEP,
                window: WindowConfig | None = None) -> World:
    """Compile ``network`` and the robot into a :class:`World`, the robot placed by
    :func:`place_robot` (default: just inside the start port, in its clamp fit, with the servo
    targets already at the clamp, so it holds even in a vertical pipe from the first step).

    ``posture="straight"`` places it unbent, resting on wall A, targets at 0; call
    :meth:`World.clamp` to clamp it. ``window`` simulates only the pipe near the robot and
    follows it (see :class:`WindowConfig`).
    """
    cfg = robot or RobotConfig()
    geo = geometry or GeometryConfig()
    t0 = time.perf_counter()
    placement = place_robot(network, cfg, start, roll, posture)
    centre = None
    if window is not None:
        # the robot's middle at its placement (the roll joint, halfway along the stations)
        centre = placement.root_qpos[:3] + 0.5 * cfg.length * placement.axis
    model, data, first, elements, timings = _compile(network, cfg, geo, timestep,
                                                     placement.root_qpos, window, centre)

    def ids(objtype: mujoco.mjtObj, count: int) -> dict[str, int]:
        out = {}
        for i in range(count):
            name = mujoco.mj_id2name(model, objtype, i)
            if name:
                out[name] = i
        return out

    world = World(
        model=model, data=data, network=network, robot=cfg, placement=placement, posture=posture,
        bodies=ids(mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        joints=ids(mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        actuators=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        geoms={n: model.geom(n).id for n in N.SECTIONS + N.WHEELS},
        sites=ids(mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        cameras=ids(mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
        pipe_geom_start=first, pipe_elements=np.asarray(elements),
        robot_geoms=_robot_geoms(model), geometry=geo, window=window,
    )
    t4 = time.perf_counter()
    _apply_placement(world, clamp)
    world.window_centre = centre
    t5 = time.perf_counter()
    timings["data_ms"] += 1e3 * (t5 - t4)
    timings["build_ms"] = 1e3 * (t5 - t0)
    world.timings = timings
    return world


#: Robot parameters a run may change after the build (domain randomisation writes these).
ROBOT_PARAMETERS = ("body_mass", "body_inertia", "actuator_gainprm", "actuator_biasprm")


def _carry_robot_parameters(old: mujoco.MjModel, old_geoms: np.ndarray, new: mujoco.MjModel,
                            new_geoms: np.ndarray, data: mujoco.MjData) -> None:
    """Copy the robot's geom friction and :data:`ROBOT_PARAMETERS` from ``old`` to ``new`` (a
    rebuild of the same robot: bodies and actuators keep their ids, the robot's geoms shift with
    the number of pipe boxes before them); recompute the derived constants when any changed
    (``mj_setConst`` uses ``data`` as scratch: call before the state is copied in)."""
    changed = not np.array_equal(new.geom_friction[new_geoms], old.geom_friction[old_geoms])
    new.geom_friction[new_geoms] = old.geom_friction[old_geoms]
    for name in ROBOT_PARAMETERS:
        changed |= not np.array_equal(getattr(new, name), getattr(old, name))
        getattr(new, name)[:] = getattr(old, name)
    if changed:
        mujoco.mj_setConst(new, data)


def _robot_geoms(model: mujoco.MjModel) -> np.ndarray:
    robot_bodies = {model.body(n).id for n in N.SECTIONS + N.WHEELS}
    return np.flatnonzero(np.isin(model.geom_bodyid, list(robot_bodies)))


def window_elements(network: PipeNetwork, centre: np.ndarray, radius: float) -> np.ndarray:
    """Indices of the elements whose centreline comes within ``radius`` of ``centre``."""
    tree, elem, _, _ = network._lookup
    return np.unique(elem[tree.query_ball_point(np.asarray(centre, dtype=float), radius)])


def window_pieces(pos: np.ndarray, half: np.ndarray, centre: np.ndarray, radius: float
                  ) -> np.ndarray:
    """Mask of the collision pieces that may reach within ``radius`` of ``centre``: those whose
    bounding sphere (centre ``pos``, radius ‖``half``‖) meets the window's sphere. Per piece, not
    per element: a tee's 600 junction slices are kept only near the robot."""
    gap = np.linalg.norm(pos - np.asarray(centre, dtype=float), axis=1)
    return gap - np.linalg.norm(half, axis=1) <= radius


def _compile(network: PipeNetwork, cfg: RobotConfig, geo: GeometryConfig, timestep: float,
             root_qpos: np.ndarray, window: WindowConfig | None, centre: np.ndarray | None
             ) -> tuple[mujoco.MjModel, mujoco.MjData, int, np.ndarray, dict[str, float]]:
    """Spec → model → data for the network's pipe (or its window) and the robot."""
    t0 = time.perf_counter()
    pos, quat, half, elements = network_piece_arrays(network, geo)
    if window is not None and centre is not None:
        keep = window_pieces(pos, half, centre, window.radius)
        pos, quat, half, elements = pos[keep], quat[keep], half[keep], elements[keep]
    t1 = time.perf_counter()
    spec = mujoco.MjSpec()
    spec.modelname = "piratenav"
    spec.compiler.degree = False
    opt = spec.option
    opt.timestep = timestep
    opt.gravity = [0.0, 0.0, -9.81]
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.stat.extent = 1.0
    # only the robot's geoms (group 0) give bodies their inertia; the pipe is static
    spec.compiler.inertiagrouprange = [0, 0]
    # the boxes go on the world body itself: measured ~1.5x faster stepping than one static
    # child body holding them (MuJoCo's broad phase then skips the 2,000 static boxes)
    first = _add_pipe_geoms(spec, spec.worldbody, pos, quat, half, cfg)
    add_robot(spec, cfg, root_qpos[:3], root_qpos[3:7])
    t2 = time.perf_counter()
    model = spec.compile()
    t3 = time.perf_counter()
    data = mujoco.MjData(model)
    t4 = time.perf_counter()
    timings = {"geometry_ms": 1e3 * (t1 - t0), "spec_ms": 1e3 * (t2 - t1),
               "compile_ms": 1e3 * (t3 - t2), "data_ms": 1e3 * (t4 - t3)}
    return model, data, first, elements, timings


def _add_pipe_geoms(spec: mujoco.MjSpec, body: mujoco.MjsBody, pos: np.ndarray, quat: np.ndarray,
                    half: np.ndarray, cfg: RobotConfig) -> int:
    """Add one box geom per piece to the static ``body``; return the first geom's id-to-be (the
    world body's geoms come first, so the pipe's are numbered from 0).

    The shared attributes live in a default class, so each box costs three attribute writes;
    passing numpy rows is faster than lists (measured: ~6 µs a box, 2,100 boxes in ~13 ms).
    """
    d = spec.add_default("pipe", spec.default)
    g = d.geom
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.contype = PIPE_CONTYPE
    g.conaffinity = PIPE_CONAFFINITY
    g.solref = [cfg.solref_timeconst, 1.0]
    g.rgba = [0.6, 0.65, 0.7, 1.0]
    g.group = PIPE_GROUP
    add = body.add_geom
    for p, q, h in zip(pos, quat, half):
        geom = add(d)
        geom.size = h
        geom.pos = p
        geom.quat = q
    return 0


def health_check(world: World, tolerance: float = 0.005) -> list[str]:
    """Problems of the current state (empty when healthy): MuJoCo warnings, non-finite state,
    robot geoms whose centre is farther from the network's centreline than the pipe's inner
    radius + ``tolerance`` (through a wall, or out of an open port)."""
    out = [f"warning {k} x{v}" for k, v in world.warnings().items()]
    d = world.data
    if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
        out.append("non-finite qpos/qvel")
        return out
    net = world.network
    for g in world.robot_geoms:
        p = d.geom_xpos[g]
        loc = net.locate(p)
        radius = _diameter_at(net, loc.element) / 2.0
        if loc.distance > radius + tolerance:
            name = mujoco.mj_id2name(world.model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
            where = "off the centreline of"
            for ref in net.open_ports:
                port = net.port(ref)
                if ref[0] == loc.element and np.dot(p - port.pos, port.dir) > 0.0:
                    where = f"out of open port {list(ref)} of"
            out.append(f"geom {name} {loc.distance:.4f} m {where} element {loc.element} "
                       f"(radius {radius:.4f})")
    return out
