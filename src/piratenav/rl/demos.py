"""Demonstrations: the scripted operator's successful episodes in a task's own observation and
action space (``piratenav demos AGENT --episodes N --out DIR``).

The operator (:mod:`piratenav.control`) writes ``ctrl`` every 0.01 s with its own controls —
wheel speeds of either sign, servo targets, apex joints in position or velocity mode — while the
env acts every ``control_dt`` through its :class:`~piratenav.envs.actions.ActionMap`. Each env
step's action is the inverse of the map applied to the operator's controls, averaged over the
operator ticks of that step and clipped to [−1, 1]:

* a servo joint's setpoint ``a = target / range`` (the target the operator's servo is given);
* a velocity-driven clamp joint ``a = 2 v / clamp_max_speed − 1`` with ``v`` the operator's apex
  velocity, or, while the operator holds that joint by its servo, the closing speed
  ``(target − q) / control_dt`` (the map can only close the V, never open it);
* wheels ``a = v / wheel_max_speed`` (the ``forward`` rule drives ``|v|``; ``sign`` adds the
  mean wheel speed's sign as the direction action);
* an apex switch ``a = v / clamp_max_speed`` while the operator drives that apex by velocity,
  ``−1`` while it holds it by its servo; a half's wheels-free action ``+1`` while the operator
  lets all its wheels roll freely, else ``−1`` (braked). A switch is read by its sign, so over an
  env step it takes the majority's sign and the mean of those ticks
  (:meth:`~piratenav.envs.actions.ActionMap.step_action`).

The observations are the task's own, with ``previous_action`` the derived action of the step
before. Each recorded episode is then replayed through ``env.step`` from its seed, and the
manifest reports the share that also succeeds on replay: the honest measure of how well the
derived actions reproduce the operator.

A folder holds ``episode-NNNN.npz`` (``obs_<key>`` arrays of the observation, ``actions``,
``rewards``, with noise ``executed``; every file written atomically) and ``manifest.json`` (the
agent, env config, seeds, noise, steps, returns and replay outcome of each episode; rewritten
after every episode, so a recording stopped early leaves a folder that clones). Episode seeds
are training-space seeds (:func:`piratenav.rl.envs.train_seed`: env index 63 of session 4095 of
run seed ``--seed``, a stream only a run's 4096th session would draw), so evaluation never sees
a demonstrated scenario.

**Noise injection** (DART, Laskey et al. 2017; ``--noise STD``): a clone trained only on the
operator's own states drifts off them and has no data there. With ``noise`` > 0 the robot
executes the operator's action plus Gaussian noise of that standard deviation in the policy's
normalised action units (the action space is [−1, 1]), drawn once per env step and held for its
ticks, on a share ``noise_fraction`` of the steps: the noise goes through the task's own
:class:`~piratenav.envs.actions.ActionMap` (:func:`noise_ctrl`) and is added to the operator's
``ctrl`` (switch components are never perturbed). The recorded label stays the operator's clean
action for the state the perturbed robot reached — the operator is closed-loop where it matters:
the approach and the drives stop on the measured tip position, follow-the-leader recomputes the
joints from the wheels' true positions every tick, the symmetric V follows the measured apex
angle and the rolls retry from the measured roll; only the clamp, release and posture ramps run
on time (their setpoints are absolute, so a perturbation there does not accumulate). A servo
the operator has switched to its velocity actuator (its forced clamp) ignores setpoint noise.
The episode's ``executed`` actions (the perturbed ones, step by step) are stored beside
``actions``, the observations' ``previous_action`` is the executed one (what a policy sees of
its own last step), and replay replays the executed actions. The noise comes from its own
stream of the episode seed, so a folder is reproducible; the manifest records ``noise``.

The top level (agent ``traverse``, ``piratenav/Traverse-v0``) records differently: one env step
is one option, and the rules walker's decision at each step
(:func:`~piratenav.hierarchy.traverse_env.rules_action`, which reads the route) is taken through
``env.step`` itself, so the pairs are the observation the policy would see and the walker's
(option, subgoal) indices; replay is the recording (every kept episode counts as replayed).

DAgger (Ross, Gordon & Bagnell 2011) for the top level (``--dagger-policy MODEL.zip``): the
env executes the learner's most likely action (or, with probability ``--beta``, the walker's),
and every observation the learner visits is labelled with the walker's decision in that state
(:func:`record_top_episode` with a model); every episode is kept, reached or not, since its
states are the ones the learner drifts into. ``--aggregate DIR`` copies an earlier folder's
episodes (the walker's demonstrations, earlier rounds) first, so ``train --demos`` clones the
aggregate; the manifest's ``dagger`` entry lists the rounds (policy, β, seed, episodes, decisions, the
learner's own success on them) and keeps the walker's recording's figures.

DAgger for enter-turn, back-turn and rotate works the same way with another labeller: the operator
cannot be asked what it would do in a state it did not reach itself (it remembers its phase), so
the labels come from :func:`~piratenav.envs.expert.expert_for`, the same turn as a per-step
policy that reads its phase off the pose (:func:`record_turn_episode`; the env must be the
servo-clamped task the expert is written for, for enter-turn the aligned one). Each row records
the mean absolute difference between the executed and the labelled action (``label_error``).
``expert=True`` (``piratenav demos --expert``) records that expert's own successful episodes
instead of the operator's, so the first clone and the DAgger rounds share one labeller.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from piratenav.errors import InputError
from piratenav.io import atomic_write_bytes, atomic_write_text

MANIFEST = "manifest.json"
#: The agents with a per-step expert (:func:`~piratenav.envs.expert.expert_for`).
EXPERT_AGENTS = ("enter-turn", "back-turn", "rotate")
#: The demonstrations' seed stream: the last env index of the last resume of run seed S.
_DEMO_ENV_INDEX = 63
_DEMO_RESUME = 4095
#: Mixed into an episode seed for its noise generator, so the noise is a stream of its own.
_NOISE_STREAM = 0xDA27


def demo_seed(seed: int, k: int) -> int:
    """Seed of demonstration attempt ``k`` for ``--seed`` ``seed``."""
    from piratenav.rl.envs import train_seed

    return train_seed(seed, _DEMO_RESUME, _DEMO_ENV_INDEX, k)


def operator_action(action_map: Any, world: Any, dt: float, free: np.ndarray | None = None
                    ) -> np.ndarray:
    """The normalised action ``action_map`` would need to reproduce the ``ctrl`` the operator
    wrote for the current tick (see the module doc), clipped to [−1, 1]; ``free`` (6,) the
    operator's free-rolling wheels (the ``brake`` rule's wheels-free actions; default none)."""
    from piratenav.envs.actions import joint_ranges
    from piratenav.robot import names as N

    robot = world.robot
    ctrl = world.data.ctrl
    out: list[float] = []
    if action_map.clamp_joint is not None:
        j = action_map.clamp_joint
        if world.clamp_mode(j) == "velocity":
            v = float(ctrl[N.APEX_VELOCITY_CTRL[j]])
        else:
            k = N.JOINT_INDEX[j]
            q = float(world.data.qpos[world.joint_qpos[k]])
            v = max(0.0, (float(ctrl[N.SERVO_CTRL][k]) - q) / dt)
        out.append(2.0 * v / robot.clamp_max_speed - 1.0)
    ranges = joint_ranges(robot)
    for j in action_map.servo_joints:
        i = N.JOINT_INDEX[j]
        out.append(float(ctrl[N.SERVO_CTRL][i]) / ranges[i])
    for j in action_map.switched_apexes:
        velocity = world.clamp_mode(j) == "velocity"
        out.append(float(ctrl[N.APEX_VELOCITY_CTRL[j]]) / robot.clamp_max_speed if velocity
                   else -1.0)
    if action_map.wheel_rule == "brake":
        halves = np.zeros((2, 3), dtype=bool) if free is None else np.reshape(free, (2, 3))
        out.extend(1.0 if bool(np.all(h)) else -1.0 for h in halves)
    if action_map.wheels:
        v = np.asarray(ctrl[N.WHEEL_CTRL])[list(action_map.wheels)] / robot.wheel_max_speed
        if action_map.wheel_rule == "forward":
            v = np.abs(v)
        out.extend(float(x) for x in v)
        if action_map.wheel_rule == "sign":
            out.append(1.0 if float(np.mean(v)) >= 0.0 else -1.0)
    return np.clip(np.asarray(out, dtype=np.float32), -1.0, 1.0)


def noise_ctrl(action_map: Any, world: Any, action: np.ndarray, noise: np.ndarray
               ) -> np.ndarray:
    """The change of ``ctrl`` that adding ``noise`` to ``action`` makes through ``action_map``
    (switch components unperturbed; the world's apex modes left as they were)."""
    from piratenav.robot import names as N

    eps = np.array(noise, dtype=np.float64)
    eps[list(action_map.switches)] = 0.0
    a = np.asarray(action, dtype=np.float64)
    modes = {j: world.clamp_mode(j) for j in N.APEX_JOINTS}
    hold = action_map.start_hold(world)
    out = [action_map.ctrl(x, world, None if hold is None else hold.copy())
           for x in (np.clip(a + eps, -1.0, 1.0), a)]
    for j, mode in modes.items():
        world.set_clamp_mode(j, mode)
    return out[0] - out[1]


def check_noise(noise: float, fraction: float) -> None:
    """Refuse a negative noise std or a noisy share outside (0, 1]."""
    if not (np.isfinite(noise) and noise >= 0.0):
        raise InputError("--noise", f"must be a standard deviation >= 0, got {noise:g}")
    if not 0.0 < fraction <= 1.0:
        raise InputError("--noise-fraction", f"must be in (0, 1], got {fraction:g}")


@dataclass
class Recording:
    """One operator episode as env steps: observations ``obs[t]`` and the operator's actions
    from them; ``executed[t]`` the action the robot executed (with noise: the perturbed one;
    DAgger: the learner's, while ``actions`` are the walker's labels; the walker alone: none);
    ``rewards[t]`` the task's reward of step t."""

    obs: list[dict[str, np.ndarray]] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    executed: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    success: bool = False
    ended_by: str = ""


def _make_run_class() -> type:
    from piratenav.envs.baseline import TASK_ENDED, BaselineRun

    class DemoRun(BaselineRun):
        """A baseline run that records every env step in the task's spaces; with ``noise``
        the robot executes the operator's action plus noise (module doc)."""

        def __init__(self, *args: Any, noise: float = 0.0, fraction: float = 1.0,
                     rng: np.random.Generator | None = None, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.recording = Recording()
            self._ticks: list[np.ndarray] = []
            self._executed: list[np.ndarray] = []
            self._ctl: Any = None
            self._noise, self._fraction = noise, fraction
            self._rng = rng or np.random.default_rng()
            self._eps = np.zeros(self.env.task.action_map.size)
            self._clean: np.ndarray | None = None

        def controller(self, order: list[int]) -> Any:
            ctl = super().controller(order)
            ctl.monitor.hooks.clear()  # one hook does the task's evaluation and the recording
            ctl.monitor.add_hook(self._tick, 1)
            if self._noise > 0.0:
                ctl.monitor.before_step = self._perturb
            self._ctl = ctl
            return ctl

        def _perturb(self, world: Any) -> None:
            amap = self.env.task.action_map
            if not self._ticks:  # a new env step: its noise
                noisy = self._rng.random() < self._fraction
                self._eps = self._rng.normal(0.0, self._noise, amap.size) if noisy \
                    else np.zeros(amap.size)
                self._eps[list(amap.switches)] = 0.0
            a = operator_action(amap, world, self.env.config.control_dt, self._ctl.free)
            self._clean = world.data.ctrl.copy()
            world.data.ctrl[:] = self._clean + noise_ctrl(amap, world, a, self._eps)

        def _tick(self, world: Any) -> str | None:
            task = self.env.task
            if self._clean is not None:  # the label is read from the operator's own ctrl
                world.data.ctrl[:] = self._clean
                self._clean = None
            self._ticks.append(operator_action(task.action_map, world, self.env.config.control_dt,
                                               self._ctl.free))
            if self._noise > 0.0:
                self._executed.append(
                    np.clip(self._ticks[-1] + self._eps, -1.0, 1.0).astype(np.float32))
            if len(self._ticks) < self._every:
                return None
            action = task.action_map.step_action(self._ticks)
            executed = task.action_map.step_action(self._executed) if self._executed else action
            self._ticks.clear()
            self._executed.clear()
            reading = self.env.sensors.read()
            self.last = task.evaluate(reading)
            self.reward += self.last.reward
            rec = self.recording
            rec.actions.append(action)
            rec.executed.append(executed)
            rec.rewards.append(float(self.last.reward))
            task.previous_action = executed
            if self.last.terminated:
                rec.success = bool(self.last.success)
                return TASK_ENDED
            if len(rec.actions) >= self.env.config.max_steps:
                return "time limit"
            rec.obs.append(task.observe(reading))
            return None

    return DemoRun


def record_episode(env: Any, seed: int, noise: float = 0.0, noise_fraction: float = 1.0
                   ) -> Recording:
    """Reset ``env`` (unwrapped) with ``seed`` and record its task's scripted baseline, the
    robot executing its actions plus ``noise`` on a share ``noise_fraction`` of the steps."""
    from piratenav.control import RunStopped, ScriptedConfig
    from piratenav.tasks import task_of_env

    check_noise(noise, noise_fraction)
    baseline = task_of_env(env).load("baseline")
    obs, _ = env.reset(seed=seed)
    run = _make_run_class()(env, ScriptedConfig(jam_time=env.config.max_episode_seconds),
                            noise=noise, fraction=noise_fraction,
                            rng=np.random.default_rng([seed, _NOISE_STREAM]))
    run.recording.obs.append(obs)
    try:
        run.recording.ended_by = baseline(run)
    except RunStopped as stop:
        run.recording.ended_by = stop.reason
    rec = run.recording
    del rec.obs[len(rec.actions):]
    return rec


def record_top_episode(env: Any, seed: int, model: Any = None, beta: float = 0.0) -> Recording:
    """Reset the top level's ``env`` (unwrapped) with ``seed`` and step it until the episode
    ends with the rules walker's decisions (:func:`~piratenav.hierarchy.traverse_env.
    rules_action`), or, given ``model`` (an SB3 policy: DAgger), with the learner's most likely
    action, each visited observation labelled with the walker's decision in that state, and
    with probability ``beta`` (drawn from ``seed``) the label executed instead (``executed``:
    what the env ran)."""
    from piratenav.hierarchy.traverse_env import rules_action

    return _labelled_episode(env, seed, lambda: rules_action(env), model, beta,
                             lambda info, _: str(info.get("reason", "truncated")))


def record_turn_episode(env: Any, seed: int, model: Any, beta: float = 0.0) -> Recording:
    """DAgger for EnterTurn-v0, BackTurn-v0 and Rotate-v0: reset ``env`` (unwrapped) with
    ``seed`` and step it with the learner ``model``'s mean action, every visited observation
    labelled with the action of the task's per-step expert
    (:func:`~piratenav.envs.expert.expert_for`) in that state; with probability ``beta`` a
    step executes the label instead (``executed``: what ran).
    Without ``model`` the expert acts alone (its own demonstration)."""
    from piratenav.envs.expert import expert_for

    expert = expert_for(env)

    def ended_by(info: dict[str, Any], truncated: bool) -> str:
        if info.get("success"):
            return "success"
        if info.get("wrong_target"):
            return "wrong target"
        return str(info.get("failure") or ("time limit" if truncated else "ended"))

    return _labelled_episode(env, seed, expert.action, model, beta, ended_by,
                             on_reset=expert.reset, dtype=np.float32)


def _labelled_episode(env: Any, seed: int, label: Callable[[], np.ndarray], model: Any,
                      beta: float, ended_by: Callable[[dict[str, Any], bool], str], *,
                      on_reset: Callable[[], None] | None = None, dtype: Any = None
                      ) -> Recording:
    """One episode from ``seed`` in which every observation is labelled with ``label()``; the
    env executes the label, or, given ``model``, the learner's most likely action (as
    ``dtype``) except on a share ``beta`` of the steps (drawn from ``seed``)."""
    rec = Recording()
    coin = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    if on_reset is not None:
        on_reset()
    while True:
        action = target = label()
        if model is not None:
            if not (beta > 0.0 and coin.random() < beta):
                action = np.asarray(model.predict(obs, deterministic=True)[0],
                                    dtype=dtype).reshape(-1)
            rec.executed.append(action)
        rec.obs.append(obs)
        rec.actions.append(target)
        obs, reward, terminated, truncated, info = env.step(action)
        rec.rewards.append(float(reward))
        if terminated or truncated:
            rec.success = bool(info.get("success", False))
            rec.ended_by = ended_by(info, truncated)
            return rec


def replay(env: Any, seed: int, actions: np.ndarray) -> bool:
    """Whether ``actions`` through ``env.step`` from ``seed`` succeed."""
    env.reset(seed=seed)
    for a in actions:
        _, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            return bool(info.get("success", False))
    return False


def _npz(rec: Recording) -> bytes:
    arrays = {f"obs_{k}": np.stack([o[k] for o in rec.obs]) for k in rec.obs[0]}
    arrays["actions"] = np.stack(rec.actions).astype(np.float32)
    if rec.executed and any(not np.array_equal(a, b) for a, b in zip(rec.actions, rec.executed)):
        arrays["executed"] = np.stack(rec.executed).astype(np.float32)
    arrays["rewards"] = np.asarray(rec.rewards, dtype=np.float32)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def record_demos(agent: str, episodes: int, out: str | Path, seed: int = 0,
                 env_overrides: dict[str, Any] | None = None, max_attempts: int | None = None,
                 log: Callable[[str], None] | None = None, noise: float = 0.0,
                 noise_fraction: float = 1.0, dagger_policy: str | Path | None = None,
                 beta: float = 0.0, aggregate: str | Path | None = None,
                 expert: bool = False) -> dict[str, Any]:
    """Record ``episodes`` successful operator episodes of ``agent`` into ``out`` (trying at most
    ``max_attempts`` seeds, default 3·episodes + 5) and return the manifest; ``noise`` and
    ``noise_fraction``: the executed actions' noise; ``expert``: the per-step expert's
    episodes instead of the operator's (enter-turn, back-turn, rotate). With ``dagger_policy``
    ``episodes`` DAgger roll-outs of that model instead, every one kept, after the episodes of
    the ``aggregate`` folder (see the module doc)."""
    import time

    import gymnasium as gym

    from piratenav.rl.config import make_config
    from piratenav.tasks import TOP_LEVEL

    config = make_config(agent, {f"env.{k}": v for k, v in (env_overrides or {}).items()})
    top = agent == TOP_LEVEL.agent
    check_noise(noise, noise_fraction)
    if top and noise > 0.0:
        raise InputError("--noise", "the top level's options are discrete: record it without noise")
    out = Path(out)
    if (out / MANIFEST).exists():
        raise InputError("--out", f"{out} already holds demonstrations; choose another --out")
    if expert and (agent not in EXPERT_AGENTS or dagger_policy is not None or noise > 0.0):
        raise InputError("--expert", f"records the per-step expert of "
                                     f"{' or '.join(EXPERT_AGENTS)}, without noise or "
                                     f"--dagger-policy (got {agent})")
    if config.env.get("action_space") == "moves" and not expert and dagger_policy is None:
        raise InputError("--expert", "env.action_space=moves has no operator actions to record "
                                     "(the operator runs its own timeline, not the moves): "
                                     "record the per-step expert's with --expert")
    model = _dagger_model(agent, dagger_policy, beta, aggregate)
    rows: list[dict[str, Any]] = []
    earlier: dict[str, Any] | None = None
    if aggregate is not None:
        earlier, rows = _copy_episodes(aggregate, agent, config, out)
    env = gym.make(config.env_id, **config.env).unwrapped
    attempts = episodes if model is not None else max_attempts or 3 * episodes + 5
    new: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    k = 0

    def manifest_now() -> dict[str, Any]:
        if model is None:
            return demo_manifest(config, seed, k, rows + new, noise, noise_fraction) | (
                {"labeller": "expert"} if expert else {})
        rnd = {"policy": str(dagger_policy), "beta": beta, "seed": seed, "episodes": len(new),
               "decisions": int(sum(r["steps"] for r in new)),
               "learner_success_rate": round(float(np.mean([r["learner_success"] for r in new])),
                                             4) if new else 0.0,
               "wall_time": round(time.perf_counter() - t0, 1)}
        return dagger_manifest(config, earlier, rows, new, rnd)

    try:
        while len(new) < episodes and k < attempts:
            s = demo_seed(seed, k)
            k += 1
            if top:
                rec = record_top_episode(env, s, model, beta)
            elif model is not None or expert:
                rec = record_turn_episode(env, s, model, beta)
                if model is None:
                    rec.executed = list(rec.actions)
            else:
                rec = record_episode(env, s, noise, noise_fraction)
            if model is None and (not rec.success or not rec.actions):
                if log is not None:
                    log(f"attempt {k}: seed {s} not kept ({rec.ended_by or 'no steps'})")
                continue
            actions = np.stack(rec.actions)
            name = f"episode-{len(rows) + len(new):04d}.npz"
            atomic_write_bytes(out / name, _npz(rec))
            row: dict[str, Any] = {"file": name, "seed": s, "steps": len(actions),
                                   "return": round(float(sum(rec.rewards)), 3)}
            if model is not None:
                executed = np.stack(rec.executed)
                row |= {"replay_success": True, "learner_success": rec.success,
                        "ended_by": rec.ended_by}
                if top:
                    row["agreement"] = round(float(np.mean(np.all(
                        executed.astype(int) == actions.astype(int), axis=1))), 4)
                    said = f"agrees with the walker in {100 * row['agreement']:.0f}%"
                else:
                    row["label_error"] = round(float(np.mean(np.abs(executed - actions))), 4)
                    said = f"mean |action - label| {row['label_error']:.3f}"
                msg = (f"roll-out {len(new) + 1}/{episodes}: seed {s}, {len(actions)} steps, "
                       f"learner {rec.ended_by}, {said}")
            else:
                row["replay_success"] = ok = True if top else replay(env, s,
                                                                     np.stack(rec.executed))
                msg = (f"episode {len(new) + 1}/{episodes}: seed {s}, {len(actions)} steps, "
                       f"replay {'succeeds' if ok else 'fails'}")
            new.append(row)
            # after every episode: a recording stopped early keeps a usable folder
            atomic_write_text(out / MANIFEST, json.dumps(manifest_now(), indent=1) + "\n")
            if log is not None:
                log(msg)
    finally:
        env.close()
    manifest = manifest_now()
    atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    return manifest


def _dagger_model(agent: str, policy: str | Path | None, beta: float,
                  aggregate: str | Path | None) -> Any:
    """The learner of a DAgger recording (None without ``policy``); bad flags are
    :class:`InputError`."""
    from piratenav.tasks import TOP_LEVEL

    if policy is None:
        if aggregate is not None or beta != 0.0:
            raise InputError("--dagger-policy", "--aggregate and --beta belong to a DAgger "
                                                "recording; give --dagger-policy MODEL.zip")
        return None
    if agent not in (TOP_LEVEL.agent, *EXPERT_AGENTS):
        raise InputError("--dagger-policy", f"DAgger labels with the rules walker "
                                            f"({TOP_LEVEL.agent}) or the per-step scripted "
                                            f"turn ({', '.join(EXPERT_AGENTS)}), not {agent}")
    if not 0.0 <= beta <= 1.0:
        raise InputError("--beta", f"must be within [0, 1], got {beta}")
    if not Path(policy).is_file():
        raise InputError("--dagger-policy", f"{policy} is not a model file")
    from stable_baselines3 import PPO

    return PPO.load(str(policy), device="cpu")


def same_env_config(recorded: dict[str, Any], config: Any) -> bool:
    """Whether episodes recorded with env config ``recorded`` (a manifest's ``env_config``)
    observe and act as ``config``'s env does: every recorded option has the same value, and an
    option the recording predates is at its default (it was added since, with the behaviour
    the recording had)."""
    from piratenav.rl.config import env_config_dict, make_config

    now = json.loads(json.dumps(env_config_dict(config)))
    default = json.loads(json.dumps(env_config_dict(make_config(config.agent))))
    return all(recorded[k] == v if k in recorded else v == default.get(k)
               for k, v in now.items()) and set(recorded) <= set(now)


def _copy_episodes(folder: str | Path, agent: str, config: Any, out: Path
                   ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Copy the episodes of ``folder`` into ``out`` (numbered from 0); its manifest and the
    copied rows."""

    manifest = _read_manifest(folder, agent, "--aggregate")
    if not same_env_config(manifest.get("env_config") or {}, config):
        raise InputError("--aggregate", f"{folder} was recorded with other env options "
                                        f"({manifest.get('env')}); give the same --set")
    rows = []
    for i, row in enumerate(manifest["episodes"]):
        name = f"episode-{i:04d}.npz"
        atomic_write_bytes(out / name, (Path(folder) / row["file"]).read_bytes())
        rows.append({**row, "file": name, "round": row.get("round", 0)})
    return manifest, rows


def dagger_manifest(config: Any, earlier: dict[str, Any] | None, rows: list[dict[str, Any]],
                    new: list[dict[str, Any]], rnd: dict[str, Any]) -> dict[str, Any]:
    """The manifest of a DAgger round ``rnd`` (its ``new`` rows) after the copied ``rows`` of
    ``earlier``: the walker's recording's seed, attempts and success rate, and the rounds."""
    prior = (earlier or {}).get("dagger", {})
    walker = prior.get("walker") or ({
        "seed": earlier["seed"], "attempts": earlier["attempts"],
        "episodes": len(earlier["episodes"]),
        "decisions": int(sum(r["steps"] for r in earlier["episodes"])),
        "operator_success_rate": earlier["operator_success_rate"],
        **({"labeller": earlier["labeller"]} if "labeller" in earlier else {})}
        if earlier else None)
    rounds = [*prior.get("rounds", []), {"round": len(prior.get("rounds", [])) + 1, **rnd}]
    for row in new:
        row["round"] = rounds[-1]["round"]
    base = demo_manifest(config, walker["seed"] if walker else rnd["seed"],
                         walker["attempts"] if walker else 0, rows + new)
    if walker:
        base["operator_success_rate"] = walker["operator_success_rate"]
        if "labeller" in walker:
            base["labeller"] = walker["labeller"]
    return base | {"dagger": {"walker": walker, "rounds": rounds}}


def demo_manifest(config: Any, seed: int, attempts: int, rows: list[dict[str, Any]],
                  noise: float = 0.0, noise_fraction: float = 1.0) -> dict[str, Any]:
    """The ``manifest.json`` of a recording of ``config``'s agent: ``rows`` (one per kept
    episode) out of ``attempts`` seeds tried, with ``noise`` on the executed actions."""
    from piratenav.rl.config import env_config_dict

    return {"agent": config.agent, "env_id": config.env_id, "env": dict(config.env),
            "env_config": env_config_dict(config), "seed": seed,
            "noise": {"std": float(noise), "fraction": float(noise_fraction)},
            "attempts": attempts,
            "episodes": rows, "operator_success_rate": round(len(rows) / max(attempts, 1), 4),
            "replay_success_rate": round(float(np.mean([r["replay_success"] for r in rows])), 4)
            if rows else 0.0}


def load_demos(folder: str | Path, agent: str, field: str = "--demos"
               ) -> tuple[dict[str, Any], list[dict[str, np.ndarray]]]:
    """(manifest, episodes) of a demonstrations folder for ``agent``; each episode a dict of
    ``obs_*``, ``actions`` and ``rewards`` arrays. Problems are :class:`InputError` on ``field``."""
    manifest = _read_manifest(folder, agent, field)
    episodes = []
    for row in manifest["episodes"]:
        with np.load(Path(folder) / row["file"]) as data:
            episodes.append({k: data[k] for k in data.files})
    return manifest, episodes


def _read_manifest(folder: str | Path, agent: str, field: str) -> dict[str, Any]:
    """The manifest of a demonstrations folder of ``agent`` with episodes; else an
    :class:`InputError` on ``field``."""
    path = Path(folder) / MANIFEST
    if not path.exists():
        raise InputError(field, f"{folder} holds no {MANIFEST} (record one with piratenav demos)")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise InputError(field, f"cannot read {path}: {err}") from None
    if manifest.get("agent") != agent:
        raise InputError(field, f"{folder} holds {manifest.get('agent')} demonstrations, not {agent}")
    if not manifest.get("episodes"):
        raise InputError(field, f"{folder} holds no episodes")
    return manifest
