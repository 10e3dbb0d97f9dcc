"""The shared machinery of the sub-policy environments: tasks, observations, the env loop.

A :class:`Task` is a sub-policy's view of a *running* simulation, separate from the episode
machinery so a frozen sub-policy can act on another running simulation (as the options of
:mod:`piratenav.hierarchy` do)::

    task = EnterTurnTask(EnterTurnConfig(goal="binary"))
    task.attach(world, sensors, task.goal_for(world.network, bend, goal="left"))
    reading = sensors.read()
    while True:
        obs = task.observe(reading)
        task.apply(policy.predict(obs)[0])
        world.step(n=task.config.substeps)
        reading = sensors.read()
        ev = task.evaluate(reading)        # ev.terms, ev.terminated, ev.success, ev.wrong_target
        if ev.terminated: break            # the option's termination

:class:`PirateEnv` wraps a task in a Gymnasium env: at reset it draws a scenario (§5.3) from its
``np_random``, builds (or reuses) the world, applies the domain randomisation, places the robot
and attaches the task; each step applies the action, steps the physics ``substeps`` times, reads
the sensors and evaluates. The reward is the sum of the task's terms; ``info`` carries each as
``reward_<name>``, and the episode's scenario: ``start`` (the start pipe's direction), ``wide``,
``reducer`` and ``configuration`` (:func:`configuration_text`: what results are split by).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, Generic, TypeVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from piratenav.envs import rewards
from piratenav.envs.actions import ActionMap, drive_action_map
from piratenav.envs.config import DriveConfig, EnvConfig, parse_config
from piratenav.envs.scenarios import (
    NetworkSpec,
    PathStart,
    StraightStart,
    apply_start,
    build_network,
    start_direction,
)
from piratenav.errors import InputError
from piratenav.pipes.network import PipeNetwork
from piratenav.robot import names as N
from piratenav.sim.camera import CameraConfig
from piratenav.sim.sensors import SensorReading, Sensors, euler_xyz
from piratenav.sim.world import ROBOT_PARAMETERS, TIMESTEP, WindowConfig, World, build_world

CfgT = TypeVar("CfgT", bound=EnvConfig)
GoalT = TypeVar("GoalT")

IMAGE_SHAPE = (64, 64, 3)
#: Bound of the wheel-speed observation (rad/s): twice the motor limit, values are clipped.
WHEEL_SPEED_BOUND = 16.0
#: A tip this far (m) beyond an open port's plane has left the network.
OUT_OF_NETWORK = 0.03


def in_another_pipe(network: PipeNetwork, point: np.ndarray, element: int) -> bool:
    """Whether ``point`` lies within a pipe of ``network`` other than ``element`` (nearer that
    pipe's centreline than half its widest opening): a tip on the axis of ``element``'s open
    port, beyond it, but in another pipe (a dead end that ends above the pipe the robot drives)
    has not left the network."""
    loc = network.locate(point)
    return loc.element != element \
        and loc.distance < 0.5 * network.elements[loc.element].max_diameter


@dataclass(frozen=True)
class StateField:
    """One slice of the ``state`` (or ``goal``) vector: name, size, bounds, unit, meaning."""

    name: str
    size: int
    low: float
    high: float
    unit: str
    description: str


@dataclass(frozen=True)
class Evaluation:
    """What a task says about the current state: reward terms by name, whether it ended, how."""

    terms: dict[str, float]
    terminated: bool
    success: bool = False
    wrong_target: bool = False
    #: Metres the front tip travelled along the pipe since the task was attached (signed).
    distance: float = 0.0
    #: Why it ended without success ("" when it did not): unstable, left network, ...
    failure: str = ""
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def reward(self) -> float:
        return float(sum(self.terms.values()))


def joint_fields(n_action: int) -> list[StateField]:
    """The fields every task's state starts with (§2.8)."""
    return [
        StateField("joint_angles", 6, -math.pi, math.pi, "rad",
                   "angles of bend_1, bend_2, roll, bend_3, bend_4, bend_5"),
        StateField("module_orientations", 21, -math.pi, math.pi, "rad",
                   "Euler XYZ (roll, pitch, yaw; world frame) of sections 0–6, back → front"),
        StateField("previous_action", n_action, -1.0, 1.0, "1",
                   "the normalised action of the previous step (zeros after attach)"),
    ]


WHEEL_FIELDS = [
    StateField("wheel_speeds", 6, -WHEEL_SPEED_BOUND, WHEEL_SPEED_BOUND, "rad/s",
               "spin rates of wheels 0–5, back → front (positive drives forward)"),
    StateField("clamp_distances", 2, 0.0, 0.5, "m",
               "§4.2 clamping distances ‖p0 − p2‖ (back) and ‖p3 − p5‖ (front)"),
]


def field_slice(fields: list[StateField], name: str) -> slice:
    """Where field ``name`` lies in a state made of ``fields``."""
    start = 0
    for f in fields:
        if f.name == name:
            return slice(start, start + f.size)
        start += f.size
    raise KeyError(name)


def box_of(fields: list[StateField]) -> spaces.Box:
    low = np.concatenate([np.full(f.size, f.low) for f in fields]).astype(np.float32)
    high = np.concatenate([np.full(f.size, f.high) for f in fields]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def common_state(reading: SensorReading, previous_action: np.ndarray) -> list[np.ndarray]:
    eul = np.concatenate([euler_xyz(q) for q in reading.module_quats])
    return [reading.joint_angles, eul, previous_action]


def wheel_state(reading: SensorReading) -> list[np.ndarray]:
    return [reading.wheel_speeds, np.array([reading.clamp_back, reading.clamp_front])]


class Task(ABC, Generic[CfgT, GoalT]):
    """A sub-policy's observation, action and evaluation on an attached World + Sensors."""

    #: Short name (``clamp_drive`` …).
    name: ClassVar[str]
    #: Names of the reward terms :meth:`evaluate` returns (``info["reward_<name>"]``).
    term_names: ClassVar[tuple[str, ...]]

    def __init__(self, config: CfgT) -> None:
        self.config = config
        self.action_map = self.make_action_map()
        self.action_space = self.make_action_space()
        spaces_ = {"image": spaces.Box(0, 255, IMAGE_SHAPE, dtype=np.uint8),
                   "state": box_of(self.state_fields())}
        if self.goal_fields():
            spaces_["goal"] = box_of(self.goal_fields())
        self.observation_space = spaces.Dict(spaces_)
        self._state_box = spaces_["state"]
        self._goal_box = spaces_.get("goal")
        self.world: World | None = None
        self.sensors: Sensors | None = None
        self.goal: GoalT | None = None
        self.previous_action = np.zeros(self.action_space.shape, dtype=np.float32)
        self.distance = 0.0
        #: Angles the braked wheels are held at (the ``brake`` wheel rule's memory, else None).
        self.wheel_hold: np.ndarray | None = None
        self._last_front: np.ndarray | None = None

    # ---- what a task declares -------------------------------------------------------------
    @abstractmethod
    def make_action_map(self) -> ActionMap: ...

    def make_action_space(self) -> spaces.Box:
        """The policy's action space: the action map's (a task whose actions choose among
        primitives, which then act through the map, declares its own)."""
        return self.action_map.space()

    def state_fields(self) -> list[StateField]:
        """Fields of ``state``, in order (the documented table)."""
        return joint_fields(int(self.action_space.shape[0])) + self.extra_state_fields()

    def extra_state_fields(self) -> list[StateField]:
        return []

    def goal_fields(self) -> list[StateField]:
        """Fields of ``goal`` (empty: no ``goal`` key)."""
        return []

    # ---- the running simulation -------------------------------------------------------------
    def attach(self, world: World, sensors: Sensors, goal: GoalT) -> None:
        """Start acting on ``world`` (already placed) towards ``goal``; resets the task's memory
        (previous action, travelled distance, previous distance of eq. 4.2)."""
        self.world, self.sensors, self.goal = world, sensors, goal
        self.previous_action = np.zeros(self.action_space.shape, dtype=np.float32)
        self.distance = 0.0
        self.wheel_hold = self.action_map.start_hold(world)
        self._front_site = world.sites[N.FRONT_TIP]
        self._rear_site = world.sites[N.REAR_TIP]
        self._last_front = self.front().copy()
        self.action_map.configure(world)
        self.on_attach()

    def on_attach(self) -> None:
        """Task-specific memory after :meth:`attach`."""

    def front(self) -> np.ndarray:
        return self._world.data.site_xpos[self._front_site]

    def rear(self) -> np.ndarray:
        return self._world.data.site_xpos[self._rear_site]

    @property
    def _world(self) -> World:
        if self.world is None:
            raise RuntimeError(f"{type(self).__name__} is not attached to a world")
        return self.world

    def apply(self, action: np.ndarray) -> None:
        """Write ``action`` (normalised, clipped to [−1, 1]) to the world's ``ctrl``."""
        a = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
        a = np.clip(np.nan_to_num(a, nan=0.0), -1.0, 1.0)
        self._world.data.ctrl[:] = self.action_map.ctrl(a, self._world, self.wheel_hold)
        self.previous_action = a

    def observe(self, reading: SensorReading) -> dict[str, np.ndarray]:
        """The observation of ``reading`` (values clipped to the declared bounds)."""
        image = reading.image if reading.image is not None else np.zeros(IMAGE_SHAPE, np.uint8)
        previous = (self.previous_action if self.config.observe_previous_action
                    else np.zeros_like(self.previous_action))
        state = np.concatenate(common_state(reading, previous)
                               + self.extra_state(reading)).astype(np.float32)
        obs = {"image": np.ascontiguousarray(image, dtype=np.uint8),
               "state": _clip(state, self._state_box)}
        if self._goal_box is not None:
            obs["goal"] = _clip(np.asarray(self.goal_observation(reading), np.float32),
                                self._goal_box)
        return obs

    def extra_state(self, reading: SensorReading) -> list[np.ndarray]:
        return []

    def goal_observation(self, reading: SensorReading) -> np.ndarray:
        raise NotImplementedError

    def track(self, reading: SensorReading) -> float:
        """Add the front tip's motion along the pipe axis to :attr:`distance`; return it."""
        p = self.front()
        if self._last_front is not None:
            self.distance += float(np.dot(p - self._last_front, reading.front.axis))
        self._last_front = p.copy()
        return self.distance

    def failure(self) -> str:
        """"unstable" (non-finite state), "left network" (a tip beyond an open port) or ""."""
        w = self._world
        d = w.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            return "unstable"
        net = w.network
        for ref in net.open_ports:
            port = net.port(ref)
            for p in (self.front(), self.rear()):
                along = float(np.dot(p - port.pos, port.dir))
                lateral = np.linalg.norm(p - port.pos - along * port.dir)
                if along > OUT_OF_NETWORK and lateral < port.diameter \
                        and not in_another_pipe(net, p, ref[0]):
                    return "left network"
        return ""

    @abstractmethod
    def evaluate(self, reading: SensorReading) -> Evaluation:
        """Reward terms, termination (the option's termination) and outcome of ``reading``;
        advances the task's memory (call once per control step)."""

    def measures(self, reading: SensorReading) -> dict[str, float]:
        """Task metrics for ``info`` (distance to the target, roll error, …); no side effects."""
        return {}


DriveCfgT = TypeVar("DriveCfgT", bound=DriveConfig)


class DriveTask(Task[DriveCfgT, GoalT]):
    """A task driving on its wheels (ClampDrive, EnterTurn, BackTurn): the §4.3.2 action
    spaces; state adds wheel speeds and clamping distances."""

    def make_action_map(self) -> ActionMap:
        c = self.config
        return drive_action_map(c.action_space, c.clamp_joint, c.forced_clamp)

    def extra_state_fields(self) -> list[StateField]:
        return list(WHEEL_FIELDS)

    def extra_state(self, reading: SensorReading) -> list[np.ndarray]:
        return wheel_state(reading)

    def clamp_term(self, reading: SensorReading) -> float:
        """Eq. 4.1's clamping component, used by every driving task (§4.3)."""
        return rewards.clamping(reading.wheel_positions[0], reading.wheel_positions[2],
                                self.config.rewards.clamp)


def _clip(x: np.ndarray, box: spaces.Box) -> np.ndarray:
    x = np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(x, box.low, box.high).astype(np.float32)


# ---- the world cache and domain randomisation -----------------------------------------------


@dataclass
class _Slot:
    network: PipeNetwork
    world: World
    sensors: Sensors
    nominal: dict[str, np.ndarray]


def _make_slot(network: PipeNetwork, window: WindowConfig | None) -> _Slot:
    world = build_world(network, window=window)
    sensors = Sensors(world, CameraConfig())
    m = world.model
    # the robot's geoms only: a windowed rebuild changes the number of pipe geoms
    nominal = {"geom_friction": m.geom_friction[world.robot_geoms].copy(),
               **{k: getattr(m, k).copy() for k in ROBOT_PARAMETERS}}
    return _Slot(network, world, sensors, nominal)


def _restore(slot: _Slot) -> None:
    m = slot.world.model
    m.geom_friction[slot.world.robot_geoms] = slot.nominal["geom_friction"]
    for k in ROBOT_PARAMETERS:
        getattr(m, k)[:] = slot.nominal[k]


def _randomize(slot: _Slot, config: EnvConfig, rng: np.random.Generator) -> dict[str, float]:
    """Draw friction, masses, motor gains and camera noise for this episode (§ domain
    randomisation); returns the drawn factors' means for ``info``."""
    r = config.randomization
    m = slot.world.model
    w = slot.world
    geoms = w.robot_geoms
    f = rng.uniform(1.0 - r.friction, 1.0 + r.friction)
    m.geom_friction[geoms, 0] = slot.nominal["geom_friction"][:, 0] * f
    bodies = np.array([w.bodies[n] for n in N.SECTIONS + N.WHEELS])
    mass = rng.uniform(1.0 - r.mass, 1.0 + r.mass, len(bodies))
    m.body_mass[bodies] = slot.nominal["body_mass"][bodies] * mass
    m.body_inertia[bodies] = slot.nominal["body_inertia"][bodies] * mass[:, None]
    gain = rng.uniform(1.0 - r.motor_gain, 1.0 + r.motor_gain, m.nu)
    m.actuator_gainprm[:, 0] = slot.nominal["actuator_gainprm"][:, 0] * gain
    m.actuator_biasprm[:, 1:3] = slot.nominal["actuator_biasprm"][:, 1:3] * gain[:, None]
    mujoco.mj_setConst(m, w.data)
    return {"dr_friction": float(f), "dr_mass": float(mass.mean()), "dr_gain": float(gain.mean())}


# ---- the env --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Episode:
    """A drawn scenario on a built network: where the robot starts and the task's goal."""

    start: StraightStart | PathStart
    goal: Any
    info: dict[str, Any] = field(default_factory=dict)
    #: What the task's results are split by (Table 6.4 style), beside the start pipe's direction,
    #: width and reducer: e.g. ``{"bend": "tee-transversal", "outlet": "up", "goal": "left"}``.
    configuration: dict[str, str] = field(default_factory=dict)


def configuration_text(configuration: dict[str, str]) -> str:
    """``info["configuration"]``: ``key=value`` words (``bend=tee-transversal outlet=up
    goal=left``)."""
    return " ".join(f"{k}={v}" for k, v in configuration.items())


class PirateEnv(gym.Env[dict[str, np.ndarray], np.ndarray], Generic[CfgT]):
    """A :class:`Task` in a Gymnasium env over scenarios drawn per episode (see module doc).

    Keyword arguments are the fields of the task's config (``config_type``); an unknown one or
    a bad value raises :class:`~piratenav.errors.InputError`. ``window`` simulates only the pipe
    near the robot (:class:`~piratenav.sim.world.WindowConfig`; for long networks, default off:
    the whole network); domain randomisation survives its rebuilds.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    config_type: ClassVar[type[EnvConfig]]
    task_type: ClassVar[type[Task[Any, Any]]]

    def __init__(self, render_mode: str | None = None, window: WindowConfig | None = None,
                 **kwargs: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise InputError("render_mode", f"must be None or 'rgb_array', got {render_mode!r}")
        if window is not None and not isinstance(window, WindowConfig):
            raise InputError("window", f"must be a WindowConfig or None, got {window!r}")
        self.window = window
        self.config: CfgT = parse_config(self.config_type, kwargs)  # type: ignore[assignment]
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / (self.config.substeps * TIMESTEP))}
        self.task = self.task_type(self.config)
        self.observation_space = self.task.observation_space
        self.action_space = self.task.action_space
        self._cache: OrderedDict[NetworkSpec, _Slot] = OrderedDict()
        self._slot: _Slot | None = None
        self._reading: SensorReading | None = None
        self._steps = 0
        self._episode: Episode | None = None
        self._dr: dict[str, float] = {}
        self._scenario: dict[str, Any] = {}

    # ---- what a task env provides -----------------------------------------------------------
    def sample_spec(self, rng: np.random.Generator) -> NetworkSpec:
        raise NotImplementedError

    def sample_episode(self, network: PipeNetwork, spec: NetworkSpec,
                       rng: np.random.Generator) -> Episode:
        raise NotImplementedError

    # ---- world handling ---------------------------------------------------------------------
    @property
    def world(self) -> World:
        if self._slot is None:
            raise RuntimeError("call reset() first")
        return self._slot.world

    @property
    def sensors(self) -> Sensors:
        if self._slot is None:
            raise RuntimeError("call reset() first")
        return self._slot.sensors

    @property
    def network(self) -> PipeNetwork:
        return self.world.network

    @property
    def episode(self) -> Episode:
        """The scenario drawn at the last :meth:`reset` (start and goal)."""
        if self._episode is None:
            raise RuntimeError("call reset() first")
        return self._episode

    def _slot_for(self, spec: NetworkSpec) -> _Slot:
        slot = self._cache.get(spec)
        if slot is not None:
            self._cache.move_to_end(spec)
            return slot
        slot = _make_slot(build_network(spec), self.window)
        if self.config.world_cache > 0:
            self._cache[spec] = slot
            while len(self._cache) > self.config.world_cache:
                self._cache.popitem(last=False)
        return slot

    def _jitter(self, spec: NetworkSpec, rng: np.random.Generator) -> NetworkSpec:
        if not self.config.randomize or self.config.randomization.diameter == 0.0:
            return spec
        r = self.config.randomization.diameter
        return replace(spec, nominal_diameter=float(spec.nominal_diameter
                                                    * rng.uniform(1.0 - r, 1.0 + r)))

    # ---- gymnasium --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        spec = self._jitter(self.sample_spec(rng), rng)
        slot = self._slot_for(spec)
        self._slot = slot
        _restore(slot)
        camera_rng = np.random.default_rng(int(rng.integers(2**63)))
        cam = slot.sensors.camera
        assert cam is not None
        noise = self.config.randomization.camera_noise if self.config.randomize else 0.0
        cam.config = replace(cam.config, noise_std=noise)
        cam.rng = camera_rng
        self._episode = self.sample_episode(slot.network, spec, rng)
        self._scenario = {"start": start_direction(slot.network), "wide": spec.wide,
                          "reducer": spec.reducer,
                          "configuration": configuration_text(self._episode.configuration)}
        self._dr = _randomize(slot, self.config, rng) if self.config.randomize else {}
        apply_start(slot.world, self._episode.start)
        slot.sensors.reset()
        self.task.attach(slot.world, slot.sensors, self._episode.goal)
        self._steps = 0
        self._reading = slot.sensors.read()
        obs = self.task.observe(self._reading)
        return obs, self._info(None)

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool,
                                                dict[str, Any]]:
        if self._slot is None:
            raise RuntimeError("call reset() before step()")
        self.task.apply(action)
        self._slot.world.step(n=self.config.substeps)
        self._steps += 1
        self._reading = self._slot.sensors.read()
        ev = self.task.evaluate(self._reading)
        obs = self.task.observe(self._reading)
        truncated = (not ev.terminated) and self._steps >= self.config.max_steps
        return obs, ev.reward, ev.terminated, truncated, self._info(ev)

    def _info(self, ev: Evaluation | None) -> dict[str, Any]:
        r = self._reading
        assert r is not None and self._episode is not None
        terms = ev.terms if ev is not None else dict.fromkeys(self.task.term_names, 0.0)
        info: dict[str, Any] = {f"reward_{k}": float(v) for k, v in terms.items()}
        info.update({
            "success": bool(ev.success) if ev else False,
            "wrong_target": bool(ev.wrong_target) if ev else False,
            "distance": float(ev.distance) if ev else 0.0,
            "failure": ev.failure if ev else "",
            "element": int(r.front.element),
            "exploration": 100.0 * float(r.exploration),
            "roll": float(r.front.roll),
            "sim_time": float(r.time),
            "steps": self._steps,
        })
        info.update(ev.extra if ev is not None else self.task.measures(r))
        info.update(self._scenario)
        info.update(self._episode.info)
        info.update(self._dr)
        return info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._reading is None:
            return None
        assert self._reading.image is not None
        return self._reading.image.copy()

    def close(self) -> None:
        self._cache.clear()
        self._slot = None

    # ---- pickling: keep the running world, drop the cache ------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_cache"] = OrderedDict()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)


def make_config(config_type: type[CfgT], **kwargs: Any) -> CfgT:
    """A task config from keyword arguments (the ``gym.make`` ones), with :class:`InputError`."""
    return parse_config(config_type, kwargs)
