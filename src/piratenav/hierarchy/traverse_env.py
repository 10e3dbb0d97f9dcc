"""``piratenav/Traverse-v0``: the learned top level's environment (§4.4, §5.3.4).

The sub-policies are frozen inside (the shipped learned options where a policy ships — today
the clamp drive — the scripted moves otherwise). One step of this environment is one *option*
the top level picks, run until its termination condition:

====== =============== ===================================================================
action option          subgoal (second action component) and initiation
====== =============== ===================================================================
0      ``clamp_drive`` none; drive the current straight run to its stop point before the next
                       bend (or to the target's far end)
1      ``rotate``      roll θ = −π + k·π/4 (k = 0..7, §4.2); needs a bend ahead
2      ``enter_turn``  k = 0..5: the Table 4.1 direction, 6: ``left``, 7: ``right`` (§4.3.3);
                       needs the front tip at the stop point before the bend
3      ``back_turn``   none; drive on until the rear tip is clear of the bend just entered
4      ``back_up``     none; reverse, clamped, :data:`BACK_UP` (the back-up/retry primitive)
====== =============== ===================================================================

An option whose initiation condition does not hold does not run (a small penalty). The
observation is what a robot that carries a map of the network knows (§4.4): the 64×64 depth
image, its joint angles and roll, and the route ahead in its own frame — the next
:attr:`TraverseConfig.waypoints` waypoints (the bends' crossing points, then the target's far
end: position and distance along the route), the outgoing direction of the next bend (in its
own frame, and the bend's incoming, outgoing and, at a tee, branch directions in the map's
frame: what the subgoals are defined in, §4.3.3), the kind of the next element, whether a bend is entered but not cleared, which option ran last and
how it ended, the distance to the next stop point (fine-scaled within
:data:`STOP_RANGE`), and what the map says of the next bend in the action's terms
(:func:`bend_hints`: the roll of its bending plane, the slot of the subgoal naming the route's
outlet) — the policy still decides when to drive, roll, enter, finish a turn or back up, which
of the eight rolls to take and whether the roll it has is good enough. Every state entry has its own bound (:func:`state_bounds`), so the
policy's input scaling keeps centimetres visible.

Reward (§4.4): ``reward_waypoint`` for each bend the front tip passes (a waypoint reached), ``reward_target`` at the
target, ``time_penalty`` per simulated second, ``idle_penalty`` for an option that could not
start; ``penalty`` and the episode's end for leaving the route (a turn subgoal that selects
another outlet, a wrong branch, a fall) or getting stuck (``max_failures`` options in a row
that failed or could not start). Scenario (§5.3.4): ``segments`` = 5, half the bends tees, every tee transversal,
a fresh network from every reset's seed.

:func:`rules_action` is the rules walker's decision in the env's current state (it reads the
route, which the policy does not see): the demonstrations of ``piratenav demos traverse`` and
the top level's scripted baseline. The trained policy ships as agent ``traverse``
(``piratenav train traverse``); :func:`run_learned_top` drives a network with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from piratenav import TOP_LEVEL_ENV
from piratenav.errors import InputError

#: The Gymnasium id and the agent name the trained top-level policy ships under.
ENV_ID = TOP_LEVEL_ENV[0]
TOP_AGENT = "traverse"
#: The options the action picks, in action order.
OPTION_NAMES = ("clamp_drive", "rotate", "enter_turn", "back_turn", "back_up")
#: Subgoal slots of the action's second component.
N_SUBGOALS = 8
#: How far ``back_up`` reverses (m).
BACK_UP = 0.08
_KINDS = ("straight", "corner", "tee", "target")
#: Bound of the route entries of the state (m; clipped to it): the waypoints' positions and
#: distances along the route.
STATE_BOUND = 10.0
#: The distance to the next stop point is clipped to ±this (m): fine resolution near the
#: point where the top level decides what follows a drive.
STOP_RANGE = 0.5


def bend_hints(t_in: np.ndarray, t_out: np.ndarray, branch: np.ndarray,
               subgoal: float | int | str | None) -> np.ndarray:
    """What the map says of the next bend in the top level's own terms: the sine and cosine of
    the roll its bending plane asks for (:func:`~piratenav.pipes.route.bend_roll` from the
    bend's map directions: incoming, outgoing, a tee's branch; either way up) and the one-hot
    action slot of the subgoal naming the route's outlet (none: zeros)."""
    from piratenav.pipes.route import roll_angle

    t_in, t_out = np.asarray(t_in, float), np.asarray(t_out, float)
    plane = np.cross(t_in, np.asarray(branch, float)) if abs(float(t_in @ t_out)) > 0.5 \
        else t_out
    roll = roll_angle(t_in, plane)
    slot = np.zeros(N_SUBGOALS)
    if subgoal is not None:
        slot[_slot("enter_turn", subgoal)] = 1.0
    return np.concatenate([[math.sin(roll), math.cos(roll)], slot])


def state_bounds(waypoints: int) -> np.ndarray:
    """The bound of each state entry (the observation space is ±it; the policies scale their
    input by it): joint angles π, the roll's sine and cosine 1, progress along the route 2,
    :data:`STATE_BOUND` for each waypoint's position and distance, 1 for the next bend's
    outgoing direction (robot frame) and its map directions, the kind one-hot, the turning and last-ok flags and the last option
    one-hot, :data:`STOP_RANGE` for the distance to the next stop point, 1 for the
    :func:`bend_hints`."""
    return np.concatenate([
        np.full(6, math.pi), np.ones(2), [2.0], np.full(4 * waypoints, STATE_BOUND),
        np.ones(3 + 9 + len(_KINDS) + 2 + len(OPTION_NAMES)), [STOP_RANGE],
        np.ones(2 + N_SUBGOALS)]).astype(np.float32)


def require_top_policy() -> Any:
    """The shipped top-level policy's path; an :class:`InputError` on ``--top`` when none
    ships."""
    from piratenav import policies

    path = policies.policy_dir(TOP_AGENT) / "model.zip"
    if not path.is_file():
        raise InputError("--top", f"learned: no trained top-level policy ships (agent "
                                  f"{TOP_AGENT}, {ENV_ID}); use --top rules")
    return path


def subgoal_value(option: str, k: int) -> float | int | str | None:
    """The subgoal of action slot ``k`` for ``option`` (see the module table)."""
    if option == "rotate":
        return -math.pi + k * math.pi / 4.0
    if option == "enter_turn":
        return k if k < 6 else ("left" if k == 6 else "right")
    return None


@dataclass(frozen=True)
class TraverseConfig:
    """The scenario and the reward of :class:`TraverseEnv` (defaults: §5.3.4)."""

    segments: int = 5
    p_tee: float = 0.5
    p_transversal: float = 1.0
    #: Straights per segment (first, fewest, most); None: the generator's defaults.
    first_length: int | None = None
    min_length: int | None = None
    max_length: int | None = None
    #: ``learned``: the shipped sub-policies where they exist; ``scripted``: none.
    options: Literal["learned", "scripted"] = "learned"
    #: A failed learned drive may hand over to the scripted drive (else the option fails).
    fallback: bool = True
    #: Waypoints ahead in the observation.
    waypoints: int = 3
    reward_waypoint: float = 1.0
    reward_target: float = 10.0
    penalty: float = -5.0
    time_penalty: float = 0.01
    idle_penalty: float = 0.1
    max_failures: int = 3
    #: Options per episode before truncation; simulated seconds (None: 60 + 60 per bend).
    max_options: int = 60
    max_sim_time: float | None = None

    @classmethod
    def from_options(cls, options: dict[str, Any]) -> TraverseConfig:
        """The config from ``gym.make`` keyword arguments; an :class:`InputError` naming an
        unknown option or a bad value."""
        names = sorted(f.name for f in fields(cls))
        for key in options:
            if key not in names:
                raise InputError(key, f"unknown option for {cls.__name__}; allowed: "
                                      f"{', '.join(names)}")
        return cls(**options)

    def __post_init__(self) -> None:
        if self.options not in ("learned", "scripted"):
            raise InputError("options", f"must be learned or scripted, got {self.options!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("segments", "waypoints", "max_failures", "max_options") and (
                    isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise InputError(f.name, f"must be a positive integer, got {v!r}")


class TraverseEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """The top level's environment (see the module doc)."""

    metadata = {"render_modes": []}

    def __init__(self, config: TraverseConfig | None = None, **overrides: Any) -> None:
        TraverseConfig.from_options(overrides)  # an unknown option: one line naming it
        self.config = replace(config or TraverseConfig(), **overrides)
        from piratenav.hierarchy.options import build_registry

        self.registry = build_registry(learned=self.config.options == "learned")
        self.action_space = spaces.MultiDiscrete([len(OPTION_NAMES), N_SUBGOALS])
        self._bound = state_bounds(self.config.waypoints)
        self.observation_space = spaces.Dict({
            "image": spaces.Box(0, 255, (64, 64, 3), dtype=np.uint8),
            "state": spaces.Box(-self._bound, self._bound, dtype=np.float32)})
        self.top: Any = None
        self._last_ok = 1.0
        #: The option the last step picked (None at the start of an episode).
        self.last_option: str | None = None

    @property
    def network(self) -> Any:
        """The current episode's pipe network."""
        return self.start["network"]

    # ---- episode -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """A fresh network from the seed; ``options`` may give instead a ``network`` (and a
        ``target`` straight, the ``run_seed`` of the start roll, an ``on_frame`` hook and its
        ``frame_every``), as :func:`run_learned_top` does."""
        super().reset(seed=seed)
        from piratenav.control import RunStopped, start_run
        from piratenav.hierarchy.options import OptionContext
        from piratenav.hierarchy.traverse import TopLevel
        from piratenav.pipes.config import NetworkConfig
        from piratenav.pipes.generate import generate
        from piratenav.pipes.route import plan_scripted_route

        c = self.config
        opts = options or {}
        net_seed = int(self.np_random.integers(2**31))
        net = opts.get("network")
        if net is None:
            net = generate(NetworkConfig.from_options(
                segments=c.segments, p_tee=c.p_tee, p_transversal=c.p_transversal,
                first_length=c.first_length, min_length=c.min_length, max_length=c.max_length),
                np.random.default_rng(net_seed), meta={"seed": net_seed})
        order, target, _ = plan_scripted_route(net, target=opts.get("target"))
        run_seed = int(opts.get("run_seed", net_seed))
        ctl, roll, rng = start_run(net, order, run_seed, None, None, None, c.max_sim_time,
                                   opts.get("on_frame"), int(opts.get("frame_every", 4)))
        self.start = {"network": net, "route": order, "target": target, "roll": roll,
                      "seed": run_seed}
        noise = np.random.default_rng(int(rng.integers(2**63)))
        self.top = TopLevel(OptionContext(ctl, noise), self.registry, fallback=c.fallback,
                            retries=0)
        self.sensors = self.top.ctx.get_sensors()
        cfg = ctl.cfg
        self._bends = ctl.route.bends
        self._stops = [b.s_entry - cfg.roll_clearance for b in self._bends] + [
            ctl.route.line.length - cfg.end_margin]
        self._cleared = 0  # bends the front tip is past
        self._entered = -1  # the last bend the front entered by enter_turn
        self._failures = 0
        self._options = 0
        self._last_ok = 1.0
        self.last_option = None
        try:
            ctl.begin()
        except RunStopped as stop:  # pragma: no cover - a fresh network settles
            raise RuntimeError(f"the robot did not settle: {stop.reason}") from None
        return self._obs(), {"network_seed": net_seed, "route": order}

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool,
                                                 dict[str, Any]]:
        from piratenav.control import RunStopped

        assert self.top is not None, "call reset() first"
        c, ctl = self.config, self.top.ctl
        a = np.asarray(action).reshape(-1)
        option, k = OPTION_NAMES[int(a[0])], int(a[1])
        t0 = ctl.time
        info: dict[str, Any] = {"option": option, "subgoal": subgoal_value(option, k)}
        reward, terminated = 0.0, False
        self._options += 1
        self.last_option = option
        try:
            ran = self._run(option, k, info)
        except RunStopped as stop:
            info["reason"] = stop.reason
            reward += c.penalty
            terminated = True
            ran = True
        reward -= c.time_penalty * (ctl.time - t0)
        if not ran:
            reward -= c.idle_penalty
            self._failures += 1
        cleared = sum(1 for b in self._bends if ctl.tip_s > b.s_exit)
        reward += c.reward_waypoint * max(0, cleared - self._cleared)
        self._cleared = max(self._cleared, cleared)
        if not terminated:
            if ctl.tip_s >= ctl.route.line.length - ctl.cfg.tolerance:
                reward += c.reward_target
                info["reason"] = "reached target"
                terminated = True
            elif info.get("reason") == "left the route":
                reward += c.penalty
                terminated = True
            elif self._failures >= c.max_failures:
                reward += c.penalty
                info["reason"] = "stuck"
                terminated = True
        info["success"] = info.get("reason") == "reached target"
        info["distance"] = float(ctl.monitor.distance)
        if terminated and not info["success"]:
            info["failure"] = info.get("reason", "")
        truncated = not terminated and self._options >= c.max_options
        return self._obs(), float(reward), terminated, truncated, info

    # ---- the options -----------------------------------------------------------------------
    def _next_bend(self) -> int:
        """Index of the next bend the front tip is not past and no turn entered (len(bends):
        none left)."""
        tip = self.top.ctl.tip_s
        return next((i for i, b in enumerate(self._bends) if tip < b.s_exit
                     and i > self._entered), len(self._bends))

    def _run(self, option: str, k: int, info: dict[str, Any]) -> bool:
        """Run ``option`` with subgoal slot ``k``; False when its initiation condition does
        not hold (nothing ran)."""
        from piratenav.hierarchy.options import Situation
        from piratenav.pipes.goals import resolve_goal

        top, ctl = self.top, self.top.ctl
        i = self._next_bend()
        bend = self._bends[i] if i < len(self._bends) else None
        s_from = self._bends[i - 1].s_exit if i > 0 else ctl.monitor.start_tip_s
        stop = self._stops[i]
        if option == "clamp_drive":
            if stop - ctl.tip_s <= 0.005 or self._turning():
                return False
            from piratenav.control import RunStopped

            try:
                top.drive(Situation("drive", stop, s_from, final=bend is None))
                ok = True
            except RunStopped as stop_:
                if not stop_.reason.startswith("clamp_drive("):
                    raise
                ok = False  # failed, no retries inside: the policy may back up
        elif option == "rotate":
            if bend is None or self._turning():
                return False
            ok = top.invoke(top.registry["rotate"], Situation(
                "rotate", stop, s_from, bend, subgoal_value(option, k))).ok
        elif option == "enter_turn":
            if bend is None or ctl.tip_s < stop - 0.02 or self._turning():
                return False
            try:
                port = resolve_goal(ctl.world.network, bend.element, subgoal_value(option, k))[1]
            except InputError:
                port = -1
            if port != bend.exit:
                info["reason"] = "left the route"
                return True
            turn = top.registry["turn"]
            ok = self._timed(lambda: turn.enter(top.ctx, Situation(  # type: ignore[attr-defined]
                "turn", self._stops[i + 1], s_from, bend, subgoal_value(option, k))),
                f"enter_turn({_kind(turn)})", subgoal_value(option, k))
            self._entered = i
        elif option == "back_turn":
            if not self._turning():
                return False
            b = self._bends[self._entered]
            turn = top.registry["turn"]
            ok = self._timed(lambda: turn.back(top.ctx, Situation(  # type: ignore[attr-defined]
                "turn", self._stops[self._entered + 1], b.s_exit, b)), f"back_turn({_kind(turn)})")
        else:
            goal = max(ctl.tip_s - BACK_UP, s_from)
            ok = top.invoke(top.back_up, Situation("back_up", goal)).ok
            top.recoveries += 1
        self._failures = 0 if ok else self._failures + 1
        self._last_ok = 1.0 if ok else 0.0
        return True

    def _timed(self, move: Any, label: str, subgoal: Any = None) -> bool:
        """Run a half-turn (scripted or learned), logged as ``label`` in the top level's option
        log; False when it failed or jammed (the episode goes on)."""
        from piratenav.control import RunStopped
        from piratenav.hierarchy.traverse import OptionRun

        top, ctl = self.top, self.top.ctl
        t0, s0, element, ticks = ctl.time, ctl.tip_s, top._element_at_tip(), ctl.ticks

        def log(ok: bool, reason: str) -> None:
            top.log.append(OptionRun(label, t0, ctl.time - t0, s0, ctl.tip_s - s0, element, ok,
                                     reason, ctl.ticks - ticks, subgoal))

        try:
            outcome = move()
        except RunStopped as stop:
            log(False, stop.reason)
            if stop.reason != "jammed":
                raise
            ctl.wheels = np.zeros(6)
            ctl.watch(None)
            return False
        log(bool(outcome.ok), outcome.reason)
        return bool(outcome.ok)

    def _turning(self) -> bool:
        """A bend is entered, the rear tip is not yet clear of it, and the front has room
        before the next stop point (a short run: the turn ends there)."""
        k, ctl = self._entered, self.top.ctl
        return (k >= 0 and ctl.rear_s <= self._bends[k].s_exit
                and ctl.tip_s < self._stops[k + 1] - 0.005)

    # ---- observation ------------------------------------------------------------------------
    def _obs(self) -> dict[str, np.ndarray]:
        ctl = self.top.ctl
        reading = self.sensors.read()
        world = ctl.world
        pos, fwd, up = world.camera_pose()
        side = np.cross(fwd, up)
        frame = np.stack([fwd, up, side])
        i = self._next_bend()
        line = ctl.route.line
        ahead: list[float] = []
        points = [b.centre for b in self._bends[i:]] + [line.points[-1]]
        along = [b.s_entry for b in self._bends[i:]] + [line.length]
        for j in range(self.config.waypoints):
            p, s = (points[j], along[j]) if j < len(points) else (points[-1], along[-1])
            ahead += [*(frame @ (np.asarray(p) - pos)), s - ctl.tip_s]
        bend = self._bends[i] if i < len(self._bends) else None
        out_dir = frame @ bend.t_out if bend is not None else np.zeros(3)
        # the map's directions of the next bend: in, out, and a tee's branch port
        mapped = np.zeros(9)
        hints = np.zeros(2 + N_SUBGOALS)
        if bend is not None:
            from piratenav.hierarchy.traverse import subgoal_of

            mapped[:6] = [*bend.t_in, *bend.t_out]
            element = world.network.elements[bend.element]
            if bend.kind == "tee":
                mapped[6:] = element.ports[2].dir
            hints = bend_hints(bend.t_in, bend.t_out, mapped[6:],
                               subgoal_of(world.network, bend))
        kind = np.zeros(len(_KINDS))
        kind[_KINDS.index(bend.kind) if bend is not None else _KINDS.index("target")] = 1.0
        roll = reading.front.roll
        last = np.zeros(len(OPTION_NAMES))
        if self.last_option is not None:
            last[OPTION_NAMES.index(self.last_option)] = 1.0
        state = np.concatenate([reading.joint_angles, [math.sin(roll), math.cos(roll)],
                                [ctl.tip_s / max(line.length, 1e-6)], ahead, out_dir, mapped,
                                kind,
                                [float(self._turning()), self._last_ok], last,
                                [self._stops[i] - ctl.tip_s], hints])
        state = np.clip(state, -self._bound, self._bound).astype(np.float32)
        image = reading.image if reading.image is not None else np.zeros((64, 64, 3), np.uint8)
        return {"image": np.ascontiguousarray(image, dtype=np.uint8), "state": state}

    def close(self) -> None:
        self.top = None


def _slot(option: str, value: float | int | str | None) -> int:
    """The action slot whose :func:`subgoal_value` is ``value`` (the nearest roll)."""
    if option == "rotate":
        return int(round((float(value) + math.pi) / (math.pi / 4))) % 8  # type: ignore[arg-type]
    if option == "enter_turn":
        return value if isinstance(value, int) else (6 if value == "left" else 7)
    return 0


def rules_action(env: TraverseEnv) -> np.ndarray:
    """The rules walker's decision (:class:`~piratenav.hierarchy.traverse.TopLevel`) as an
    action of ``env`` in its current state: back up after an option that failed; finish a
    turn entered; at the stop point before a bend roll to the roll it asks for (once: the
    slot nearest that roll), then enter it with the subgoal that selects the route's outlet
    (:func:`~piratenav.hierarchy.traverse.subgoal_of`); else drive on. It reads the route —
    what the policy learns to do from its observation alone."""
    from piratenav.hierarchy.traverse import subgoal_of

    ctl = env.top.ctl
    if env._last_ok == 0.0 and env.last_option != "back_up":
        return np.array([OPTION_NAMES.index("back_up"), 0])
    if env._turning():
        return np.array([OPTION_NAMES.index("back_turn"), 0])
    i = env._next_bend()
    if i < len(env._bends) and ctl.tip_s >= env._stops[i] - 0.02:
        bend = env._bends[i]
        roll = ctl.required_roll(bend)
        if not ctl.roll_ok(roll) and env.last_option != "rotate":
            return np.array([OPTION_NAMES.index("rotate"), _slot("rotate", roll)])
        goal = subgoal_of(ctl.world.network, bend)
        return np.array([OPTION_NAMES.index("enter_turn"), _slot("enter_turn", goal)])
    return np.array([OPTION_NAMES.index("clamp_drive"), 0])


def _kind(option: Any) -> str:
    """``learned`` or ``scripted``: how a registry's option moves (its half-turns' log label)."""
    from piratenav.hierarchy.options import LearnedOption

    return "learned" if isinstance(option, LearnedOption) else "scripted"


def run_learned_top(network: Any, policy: Any, *, seed: int = 0, target: int | None = None,
                    options: Literal["learned", "scripted"] = "learned",
                    fallback: bool = True, max_sim_time: float | None = None,
                    on_frame: Any = None, frame_every: int = 4,
                    deterministic: bool = True, registry: Any = None) -> Any:
    """Traverse ``network`` with a trained top-level policy (an SB3 model zip trained on
    Traverse-v0) choosing the options, until the episode ends; the
    :class:`~piratenav.hierarchy.traverse.HierarchyResult` of the run. ``deterministic``: the
    most likely option and subgoal (argmax); else sampled, with torch's generator seeded from
    ``seed``. ``registry``: the options to run instead of ``options``' (a
    :func:`~piratenav.hierarchy.options.build_registry` result)."""
    import time

    import torch
    from stable_baselines3 import PPO

    from piratenav.hierarchy.traverse import HierarchyResult

    t_wall = time.perf_counter()
    env = TraverseEnv(options=options, fallback=fallback, max_sim_time=max_sim_time,
                      max_options=1000)
    if registry is not None:
        env.registry = registry
    model = PPO.load(str(policy), device="cpu")
    torch.manual_seed(seed)
    obs, _ = env.reset(seed=seed, options={"network": network, "target": target,
                                           "run_seed": seed, "on_frame": on_frame,
                                           "frame_every": frame_every})
    reason = "options exhausted"
    while True:
        action, _ = model.predict(obs, deterministic=deterministic)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            reason = info.get("reason", reason)
            break
    top, ctl, start = env.top, env.top.ctl, env.start
    return HierarchyResult(
        success=reason == "reached target", reason=reason, sim_time=ctl.time,
        distance=ctl.monitor.distance, elements_visited=list(ctl.monitor.visited),
        route=start["route"], target=start["target"], start_roll=start["roll"], seed=seed,
        log=top.log, fallbacks=top.fallbacks, recoveries=top.recoveries,
        substitutes=top.substitutes, registry=env.registry.describe(),
        why=dict(env.registry.why), wall_time=time.perf_counter() - t_wall,
        problems=ctl.monitor.all_problems())
