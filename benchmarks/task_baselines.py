"""What chance, a fixed action, the scripted operator and a learned policy score on every task
(issue #13): the rows every learned figure stands beside.

    MUJOCO_GL=egl .venv/bin/python benchmarks/task_baselines.py [--episodes N] [--seed S]
        [--screen K] [--agents A,B] [--policy AGENT=PATH ...] [--json]
        [--out results/task_baselines]

For each task of :data:`piratenav.tasks.TASKS`, on the same fresh evaluation seeds
(:func:`piratenav.rl.envs.eval_seed` ``(S, k)``: odd, never a training episode's) and with domain
randomisation on:

* ``random``: uniform random actions (the action space seeded with the episode's seed);
* ``constant``: the best of a few constant actions (:func:`constants`), picked on ``K`` other
  evaluation seeds (indices from ``2**20``) so the pick is not tuned on the reported seeds;
* ``scripted``: the operator's moves (:func:`piratenav.envs.baseline.scripted_episode`);
* ``learned (mean)`` / ``learned (sampled)``: the policy of ``--policy AGENT=PATH``, else the
  shipped one (:mod:`piratenav.policies`) when there is one, through :mod:`piratenav.rl.evaluate`.

Each episode runs under ``success_rule="held"`` (the default: the state the next option starts
from); the thesis's definition is read from the same episode's ``info["success_thesis"]``, which
is what a ``success_rule="thesis"`` run with the same actions would score (it ends no later).
Success is reported overall and per configuration, in the groups ``piratenav eval`` splits a
policy's success by (:func:`piratenav.rl.metrics.groups`: start direction, wide start pipe,
reducer, the bend kind, where the target outlet leads, the goal), so that
:mod:`piratenav.rl.baselines` sets them beside it. Writes ``OUT.json`` and ``OUT.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import piratenav  # noqa: F401  (registers the environments)
from piratenav.envs.base import PirateEnv
from piratenav.envs.baseline import scripted_episode
from piratenav.errors import InputError
from piratenav.io import atomic_write_text
from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig, clamp_targets
from piratenav.rl.envs import eval_seed
from piratenav.rl.metrics import groups as configuration_groups
from piratenav.tasks import AGENTS, TaskSpec, agent_task

ROOT = Path(__file__).resolve().parents[1]
#: Every baseline's env: the task's defaults with domain randomisation on.
ENV_KWARGS: dict[str, Any] = {"randomize": True, "success_rule": "held"}
#: Episode indices of the constant actions' screening seeds (apart from the reported ones).
SCREEN_FROM = 1 << 20
#: Steering of the head (rad) in the steering constants.
HEAD = 0.6

Act = Callable[[dict[str, np.ndarray]], np.ndarray]


# ---- constant actions ----------------------------------------------------------------------


def stance(diameter: float = 0.1) -> dict[str, float]:
    """Joint targets (rad) of both V's clamped in a pipe of ``diameter`` (the clamp fit with
    the apexes bent further, as the operator clamps)."""
    return clamp_targets(RobotConfig(), diameter, "both")


def action_of(env: PirateEnv, joints: dict[str, float], clamp: float, wheels: float) -> np.ndarray:
    """The normalised action with servo setpoints ``joints`` (rad; missing: 0), the forced
    clamp velocity ``clamp`` (normalised; a switched apex gets the same speed, wheels braked)
    and every wheel at ``wheels`` (normalised)."""
    amap = env.task.action_map
    out: list[float] = []
    if amap.clamp_joint is not None:
        out.append(clamp)
    out += [joints.get(j, 0.0) / (math.pi if j == N.ROLL else 2.0) for j in amap.servo_joints]
    out += [0.5 * (clamp + 1.0)] * len(amap.switched_apexes)
    out += [wheels] * len(amap.wheels)
    if amap.wheel_rule == "sign":
        out.append(1.0)
    if amap.wheel_rule == "brake":
        out += [-1.0, -1.0]
    return np.clip(np.array(out, np.float32), -1.0, 1.0)


def constants(env: PirateEnv) -> dict[str, np.ndarray]:
    """The constant actions tried on ``env``'s action space, by name."""
    zeros = np.zeros(env.action_space.shape, np.float32)
    if getattr(env.config, "action_space", None) == "moves":  # Rotate's moves: one, always
        from piratenav.envs.rotate_expert import MOVES

        return {f"always {move}": np.where(np.arange(len(MOVES)) == k, 1.0, -1.0)
                .astype(np.float32) for k, move in enumerate(MOVES)}
    if not env.task.action_map.wheels:  # Rotate: the roll joint is the lever
        def rolled(roll: float) -> np.ndarray:
            return action_of(env, {**stance(), N.ROLL: roll}, 1.0, 0.0)

        return {"zeros": zeros,
                "clamp full, joints 0": action_of(env, {}, 1.0, 0.0),
                "clamp stance": rolled(0.0),
                "clamp stance, roll +π/2": rolled(math.pi / 2),
                "clamp stance, roll −π/2": rolled(-math.pi / 2),
                "clamp stance, roll π": rolled(math.pi)}
    return {"zeros": zeros,
            "wheels full, clamp full, joints 0": action_of(env, {}, 1.0, 1.0),
            "clamp stance, wheels full": action_of(env, stance(), 1.0, 1.0),
            "clamp stance, wheels half": action_of(env, stance(), 1.0, 0.5),
            "clamp stance, wheels full, head +0.6": action_of(env, {**stance(), N.BEND_5: HEAD},
                                                              1.0, 1.0),
            "clamp stance, wheels full, head −0.6": action_of(env, {**stance(), N.BEND_5: -HEAD},
                                                              1.0, 1.0)}


# ---- episodes ------------------------------------------------------------------------------


def record(env: PirateEnv, reset_info: dict[str, Any], success: bool, wrong: bool,
           failure: str, sim_time: float) -> dict[str, Any]:
    """An episode's outcome and its configuration groups (the evaluation's,
    :func:`piratenav.rl.metrics.groups`, from the env's reset ``info``)."""
    return {"success": bool(success), "success_thesis": bool(env.task.outcome.thesis),
            "wrong_target": bool(wrong), "failure": failure, "sim_time": round(sim_time, 2),
            "groups": configuration_groups(reset_info)}


def policy_episode(env: PirateEnv, seed: int, act: Act, reset: Callable[[], None] | None = None
                   ) -> dict[str, Any]:
    """One episode of ``act`` from ``env.reset(seed=seed)``."""
    obs, info0 = env.reset(seed=seed)
    env.action_space.seed(seed)
    if reset is not None:
        reset()
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            return record(env, info0, info["success"], info["wrong_target"], info["failure"],
                          info["sim_time"])


def scripted(env: PirateEnv, seed: int) -> dict[str, Any]:
    r = scripted_episode(env, seed)
    return record(env, r.info, r.success, r.wrong_target, "" if r.success else r.ended_by,
                  r.sim_time)


def summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Rates overall and per configuration group."""
    def rates(rs: Sequence[dict[str, Any]]) -> dict[str, Any]:
        n = len(rs)
        return {"episodes": n, "held": sum(r["success"] for r in rs) / n,
                "thesis": sum(r["success_thesis"] for r in rs) / n,
                "wrong_target": sum(r["wrong_target"] for r in rs) / n}

    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        for g in r["groups"]:
            groups.setdefault(g, []).append(r)
    failures: dict[str, int] = {}
    for r in rows:
        if r["failure"]:
            failures[r["failure"]] = failures.get(r["failure"], 0) + 1
    return {**rates(rows), "failures": failures,
            "groups": {g: rates(rs) for g, rs in sorted(groups.items())}}


def learned_actor(spec: TaskSpec, policy: str | None, deterministic: bool,
                  env_kwargs: dict[str, Any] | None = None
                  ) -> tuple[dict[str, Any], Callable[[], None], Act, str]:
    """(env kwargs, reset, act, model path) of ``policy`` (None: the shipped one) on its own
    env config with ``env_kwargs`` (default :data:`ENV_KWARGS`) on top."""
    import torch

    from piratenav.rl.evaluate import _check_state_shape, _torch_actor, load_model, resolve_policy
    from piratenav.rl.export import load_obs_norm

    torch.set_num_threads(1)
    path, config = resolve_policy(spec.agent, policy)
    kwargs = {**(dict(config.env) if config is not None else {}), **(env_kwargs or ENV_KWARGS)}
    model = load_model(path, config)
    probe = gym.make(spec.env_id, **kwargs)
    _check_state_shape("--policy", path, tuple(model.observation_space["state"].shape), probe)
    probe.close()
    reset, act = _torch_actor(model, deterministic, load_obs_norm(path))
    return kwargs, reset, act, str(path)


def run_task(spec: TaskSpec, episodes: int, seed: int, screen: int, policy: str | None,
             log: Callable[[str], Any], env_options: dict[str, Any] | None = None
             ) -> dict[str, Any]:
    """Every baseline of ``spec``'s task on the same seeds (``env_options`` on top of
    :data:`ENV_KWARGS`, e.g. the action space and scenario a learned policy was trained on)."""
    seeds = [eval_seed(seed, k) for k in range(episodes)]
    env_kwargs = {**ENV_KWARGS, **(env_options or {})}
    env: PirateEnv = gym.make(spec.env_id, **env_kwargs).unwrapped
    out: dict[str, Any] = {"env_id": spec.env_id, "env": dict(env_kwargs), "baselines": {}}

    def add(name: str, rows: list[dict[str, Any]], t0: float, **extra: Any) -> None:
        s = summary(rows)
        out["baselines"][name] = {**s, **extra, "wall_s": round(time.perf_counter() - t0, 1)}
        log(f"{spec.agent:12s} {name:18s} held {100 * s['held']:5.1f}%  "
            f"thesis {100 * s['thesis']:5.1f}%  ({time.perf_counter() - t0:.0f} s)")

    t0 = time.perf_counter()
    add("random", [policy_episode(env, s, lambda _: env.action_space.sample()) for s in seeds], t0)

    t0 = time.perf_counter()
    screen_seeds = [eval_seed(seed, SCREEN_FROM + k) for k in range(screen)]
    tried: dict[str, dict[str, float]] = {}
    for name, a in constants(env).items():
        rows = [policy_episode(env, s, lambda _, a=a: a) for s in screen_seeds]
        s = summary(rows)
        tried[name] = {"held": s["held"], "thesis": s["thesis"]}
    best = max(tried, key=lambda k: (tried[k]["held"], tried[k]["thesis"]))
    action = constants(env)[best]
    add("constant", [policy_episode(env, s, lambda _: action) for s in seeds], t0,
        action=best, screened=tried, screen_episodes=screen)

    t0 = time.perf_counter()
    add("scripted", [scripted(env, s) for s in seeds], t0)
    env.close()

    if policy is None and spec.agent not in _shipped():
        return out
    for deterministic, name in ((True, "learned (mean)"), (False, "learned (sampled)")):
        t0 = time.perf_counter()
        kwargs, reset, act, path = learned_actor(spec, policy, deterministic, env_kwargs)
        lenv: PirateEnv = gym.make(spec.env_id, **kwargs).unwrapped
        add(name, [policy_episode(lenv, s, act, reset) for s in seeds], t0, policy=path,
            env=kwargs)
        lenv.close()
    return out


def _shipped() -> list[str]:
    from piratenav.policies import available

    return available()


# ---- output --------------------------------------------------------------------------------


def pct(x: float) -> str:
    return f"{100 * x:.0f}%"


def markdown(doc: dict[str, Any]) -> str:
    lines = ["# Task baselines: chance, a constant action, the operator, a learned policy", "",
             f"Reproduce: `{doc['command']}`  ",
             f"Machine: {doc['machine']}; evaluation seeds `{doc['seeds']}`; constants picked on "
             f"`{doc['screen_seeds']}`; wall {doc['wall_s']} s.", "",
             "Success under `held` (the default: the state the next option starts from — "
             "clamped, Rotate's roll held 0.5 s with both V's clamped) and under `thesis` (the "
             "thesis's instantaneous definitions), on the same episodes. Domain randomisation "
             "on.", ""]
    for agent, task in doc["tasks"].items():
        base = task["baselines"]
        lines += [f"## {agent} (`{task['env_id']}`)", ""]
        if task.get("command"):
            lines += [f"Measured by `{task['command']}`; env options `{json.dumps(task['env'])}`.",
                      ""]
        lines += [
                  "| baseline | episodes | held | thesis | wrong target | failures |",
                  "|---|---|---|---|---|---|"]
        for name, b in base.items():
            label = f"constant: {b['action']}" if name == "constant" else name
            fails = ", ".join(f"{k} {v}" for k, v in sorted(b.get("failures", {}).items())) or "—"
            lines.append(f"| {label} | {b['episodes']} | {pct(b['held'])} | {pct(b['thesis'])} | "
                         f"{pct(b.get('wrong_target', 0.0))} | {fails} |")
        groups = sorted({g for b in base.values() for g in b.get("groups", {})})
        lines += ["", "Per configuration, held (thesis):", "",
                  "| configuration | " + " | ".join(base) + " |",
                  "|---|" + "---|" * len(base)]
        for g in groups:
            cells = []
            for b in base.values():
                r = b.get("groups", {}).get(g)
                cells.append(f"{pct(r['held'])} ({pct(r['thesis'])}) of {r['episodes']}"
                             if r else "—")
            lines.append(f"| {g} | " + " | ".join(cells) + " |")
        c = base["constant"]
        lines += ["", f"Constants tried ({c['screen_episodes']} screening episodes each, held / "
                      "thesis): " + "; ".join(f"{k} {pct(v['held'])} / {pct(v['thesis'])}"
                                             for k, v in c["screened"].items()), ""]
    return "\n".join(lines) + "\n"


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def parse_policies(items: Sequence[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        agent, sep, path = item.partition("=")
        if not sep or not path:
            raise InputError("--policy", f"expected AGENT=PATH, got {item!r}")
        out[agent_task(agent, "--policy").agent] = path
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--screen", type=int, default=6, help="screening episodes per constant")
    ap.add_argument("--agents", default=",".join(AGENTS))
    ap.add_argument("--policy", action="append", default=[], metavar="AGENT=PATH")
    ap.add_argument("--json", action="store_true", help="print the JSON document")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "task_baselines")
    ap.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE",
                    help="an env option for every task of this run (repeatable)")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other tasks of an existing OUT.json (replace only these)")
    args = ap.parse_args(argv)
    try:
        if args.episodes < 1 or args.screen < 1:
            raise InputError("--episodes", "--episodes and --screen must be at least 1")
        if args.seed < 0:
            raise InputError("--seed", f"must be >= 0, got {args.seed}")
        policies = parse_policies(args.policy)
        agents = [agent_task(a.strip(), "--agents").agent for a in args.agents.split(",")]
        from piratenav.cli.args import assignments

        env_options = assignments(args.set, prefix="env.", command="task_baselines")
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    log = (lambda m: print(m, file=sys.stderr, flush=True)) if args.json else \
        (lambda m: print(m, flush=True))
    t0 = time.perf_counter()
    command = "MUJOCO_GL=egl .venv/bin/python benchmarks/task_baselines.py " + " ".join(
        sys.argv[1:] if argv is None else argv)
    tasks: dict[str, Any] = {}
    old = Path(args.out).with_suffix(".json")
    if args.merge and old.exists():
        tasks = {k: v for k, v in json.loads(old.read_text())["tasks"].items()
                 if k not in agents}
    doc: dict[str, Any] = {}
    for a in agents:  # the files after every task: a long run killed keeps what it measured
        tasks[a] = run_task(agent_task(a), args.episodes, args.seed, args.screen,
                            policies.get(a), log, env_options)
        tasks[a]["command"] = command.strip()
        doc = write(args, command.strip(), time.perf_counter() - t0, tasks)
    print(json.dumps(doc, indent=1) if args.json else markdown(doc))
    return 0


def write(args: argparse.Namespace, command: str, wall: float, tasks: dict[str, Any]
          ) -> dict[str, Any]:
    """Write ``OUT.json`` and ``OUT.md`` of the tasks measured so far; the document."""
    doc = {"command": command,
           "machine": f"{cpu_name()} ({os.cpu_count()} cores), Python "
                      f"{platform.python_version()}, MuJoCo {mujoco.__version__}",
           "seeds": f"eval_seed({args.seed}, k) = 2*(({args.seed}<<32)|k)+1, "
                    f"k=0..{args.episodes - 1}",
           "screen_seeds": f"eval_seed({args.seed}, k), "
                           f"k={SCREEN_FROM}..{SCREEN_FROM + args.screen - 1}",
           "wall_s": round(wall, 1), "tasks": tasks}
    out = Path(args.out)
    atomic_write_text(out.with_suffix(".json"), json.dumps(doc, indent=1) + "\n")
    atomic_write_text(out.with_suffix(".md"), markdown(doc))
    return doc


if __name__ == "__main__":
    raise SystemExit(main())
