"""PPO training throughput against the simulator's own speed, in one run (prints one JSON object).

    .venv/bin/python benchmarks/bench_train.py [--agent clamp-drive] [--model old-cnn|new-cnn|lstm]
        [--timesteps 16384] [--envs 2] [--env-steps 2000] [--seed 0] [--set KEY=VALUE ...]

First one env alone steps ``--env-steps`` random actions in this process (resets included):
``env_steps_per_s``. Then ``piratenav train`` runs with the agent's default config (the defaults a
user gets) for ``--timesteps`` steps on ``--envs`` envs: ``train_steps_per_s`` is the steps over
the whole ``train()`` call (env start-up, model build and the final save included),
``learn_steps_per_s`` over the learning loop alone. ``ratio`` is
``train_steps_per_s / (envs · env_steps_per_s)``: the share of what ``envs`` envs could step
alone. ``rollout_s`` / ``update_s`` are per iteration (the update's time runs from the end of a
rollout to the start of the next one), ``cpu_cores`` the process tree's CPU time over the
learning loop's wall time. Never asserts on wall time.

``--profile`` times the parts of the training (wrapping them: ~1 µs a call) and adds
``breakdown``: seconds per PPO iteration spent in each part of the learner process — the env that steps in this process (steps, resets and world builds apart), waiting for
and transferring from the worker processes, policy inference during the rollout, the VecEnv
wrappers (VecNormalize, image transpose), the rollout buffer, the callbacks, and the PPO update
(forward, backward, optimizer, the rest) — with ``share`` of the iteration for each.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import piratenav.rl.train  # noqa: F401  (first: it sets OMP_WAIT_POLICY before torch loads)
from stable_baselines3.common.callbacks import BaseCallback


def _tree_cpu_seconds(root: int) -> float:
    """User + system CPU seconds of ``root`` and all its live descendants (Linux ``/proc``)."""
    parent: dict[int, int] = {}
    times: dict[int, float] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parent[int(entry)] = int(fields[1])
        times[int(entry)] = (int(fields[11]) + int(fields[12])) / tick
    total, todo = 0.0, [root]
    while todo:
        pid = todo.pop()
        total += times.get(pid, 0.0)
        todo.extend(p for p, pp in parent.items() if pp == pid)
    return total


class IterationTimer(BaseCallback):
    """Per-iteration rollout and update wall times, and the process tree's CPU use."""

    def __init__(self) -> None:
        super().__init__()
        self.rollout_s: list[float] = []
        self.update_s: list[float] = []
        self._mark = 0.0
        self._start = 0.0
        self._cpu0 = 0.0
        self.learn_s = 0.0
        self.cpu_s = 0.0

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()
        self._cpu0 = _tree_cpu_seconds(os.getpid())

    def _on_rollout_start(self) -> None:
        now = time.perf_counter()
        if self.rollout_s:
            self.update_s.append(now - self._mark)
        self._mark = now

    def _on_rollout_end(self) -> None:
        now = time.perf_counter()
        self.rollout_s.append(now - self._mark)
        self._mark = now

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        now = time.perf_counter()
        self.update_s.append(now - self._mark)
        self.learn_s = now - self._start
        self.cpu_s = _tree_cpu_seconds(os.getpid()) - self._cpu0


def env_steps_per_s(env_id: str, env_kwargs: dict[str, Any], steps: int, seed: int) -> float:
    """Random-action steps per second of one env in this process, resets included."""
    import gymnasium as gym

    import piratenav  # noqa: F401

    env = gym.make(env_id, **env_kwargs)
    env.action_space.seed(seed)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - t0
    env.close()
    return steps / elapsed


def _r(values: list[float]) -> list[float]:
    return [round(v, 2) for v in values]


#: The parts of the breakdown: name → (module, class or None, attribute) whose calls are timed.
_PARTS: dict[str, tuple[str, str | None, str]] = {
    "in_process_env": ("piratenav.rl.envs", "_InProcessRemote", "send"),
    "in_process_resets": ("stable_baselines3.common.monitor", "Monitor", "reset"),
    "world_builds": ("piratenav.sim.world", None, "_compile"),
    "step_wait": ("stable_baselines3.common.vec_env.subproc_vec_env", "SubprocVecEnv", "step_wait"),
    "wrappers": ("stable_baselines3.common.vec_env.vec_transpose", "VecTransposeImage",
                 "step_wait"),
    "inference": ("stable_baselines3.common.policies", "ActorCriticPolicy", "forward"),
    "rollout_buffer": ("stable_baselines3.common.buffers", "DictRolloutBuffer", "add"),
    "callbacks": ("stable_baselines3.common.callbacks", "BaseCallback", "on_step"),
    "rollout": ("stable_baselines3.common.on_policy_algorithm", "OnPolicyAlgorithm",
                "collect_rollouts"),
    "update": ("stable_baselines3.ppo.ppo", "PPO", "train"),
    "update_forward": ("stable_baselines3.common.policies", "ActorCriticPolicy",
                       "evaluate_actions"),
    "update_backward": ("torch", "Tensor", "backward"),
    "update_optimizer": ("torch.optim.adam", "Adam", "step"),
}


class PartTimers:
    """Wall time spent in each of :data:`_PARTS` in this process (outermost calls only, so a
    recursive or nested call is not counted twice), by wrapping them while the ``with`` lasts."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(_PARTS, 0.0)
        self._saved: list[tuple[Any, str, Any]] = []

    def __enter__(self) -> PartTimers:
        import importlib

        for part, (module, cls, attr) in _PARTS.items():
            owner = importlib.import_module(module)
            owner = getattr(owner, cls) if cls else owner
            original = owner.__dict__[attr] if cls else getattr(owner, attr)
            self._saved.append((owner, attr, original))
            setattr(owner, attr, self._timed(part, original))
        return self

    def _timed(self, part: str, original: Any) -> Any:
        depth = [0]
        seconds = self.seconds

        def timed(*args: Any, **kwargs: Any) -> Any:
            depth[0] += 1
            t0 = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    seconds[part] += time.perf_counter() - t0

        return timed

    def __exit__(self, *exc: Any) -> None:
        for owner, attr, original in reversed(self._saved):
            setattr(owner, attr, original)

    def breakdown(self, iterations: int) -> dict[str, dict[str, float]]:
        """Seconds per iteration (and share of one) of each part; ``wrappers`` and
        ``wait_and_transfer`` are net of what they call, ``*_other`` the rest of their phase."""
        c = {k: v / max(iterations, 1) for k, v in self.seconds.items()}
        parts = {
            "in_process_env_steps": c["in_process_env"] - c["in_process_resets"],
            "in_process_resets": c["in_process_resets"] - c["world_builds"],
            "world_builds": c["world_builds"],
            "wait_and_transfer": c["step_wait"],
            "wrappers": c["wrappers"] - c["step_wait"],
            "inference": c["inference"],
            "rollout_buffer": c["rollout_buffer"],
            "callbacks": c["callbacks"],
        }
        parts["rollout_other"] = c["rollout"] - sum(parts.values())
        parts.update(update_forward=c["update_forward"], update_backward=c["update_backward"],
                     update_optimizer=c["update_optimizer"])
        parts["update_other"] = (c["update"] - c["update_forward"] - c["update_backward"]
                                 - c["update_optimizer"])
        total = c["rollout"] + c["update"]
        return {k: {"s": round(v, 3), "share": round(v / total, 3) if total else 0.0}
                for k, v in parts.items()}


def bench(agent: str, model: str | None, timesteps: int, envs: int, env_steps: int, seed: int,
          overrides: dict[str, Any] | None = None, profile: bool = False) -> dict[str, Any]:
    """Measure ``env_steps_per_s`` and then a training run; see the module doc."""
    from piratenav.rl.config import make_config
    from piratenav.rl.train import train

    over: dict[str, Any] = {"train.timesteps": timesteps, "train.n_envs": envs, "train.seed": seed,
                            **(overrides or {})}
    if model:
        over["policy.model"] = model
    config = make_config(agent, over)
    env_rate = env_steps_per_s(config.env_id, dict(config.env), env_steps, seed)
    timer = IterationTimer()
    with tempfile.TemporaryDirectory(prefix="bench_train-") as tmp:
        timers = PartTimers()
        t0 = time.perf_counter()
        with timers if profile else contextlib.nullcontext():
            result = train(config, Path(tmp) / "run", progress=False, callbacks=[timer])
        wall = time.perf_counter() - t0
    rate = result.timesteps / wall
    extra = {"breakdown": timers.breakdown(len(timer.rollout_s))} if profile else {}
    return {
        "agent": agent, "model": config.policy.model, "envs": envs, "timesteps": result.timesteps,
        "n_steps": config.ppo.n_steps, "batch_size": config.ppo.batch_size,
        "n_epochs": config.ppo.n_epochs, "torch_threads": config.train.torch_threads,
        "env_steps_per_s": round(env_rate, 1),
        "train_steps_per_s": round(rate, 1),
        "learn_steps_per_s": round(result.timesteps / timer.learn_s, 1),
        "ratio": round(rate / (envs * env_rate), 3),
        "train_wall_s": round(wall, 2),
        "rollout_s": _r(timer.rollout_s), "update_s": _r(timer.update_s),
        "cpu_cores": round(timer.cpu_s / timer.learn_s, 2),
        "load_average": [round(x, 2) for x in os.getloadavg()], **extra,
    }


def main() -> None:
    from piratenav.rl.config import AGENTS, parse_assignment

    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agent", default="clamp-drive", choices=AGENTS)
    parser.add_argument("--model", choices=("old-cnn", "new-cnn", "lstm"),
                        help="policy model (default: the agent's)")
    parser.add_argument("--timesteps", type=int, default=16_384)
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--env-steps", type=int, default=2000,
                        help="random-action steps of the one-env measurement")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="config override (as piratenav train --set)")
    parser.add_argument("--profile", action="store_true",
                        help="time the parts of the training: add the per-iteration breakdown")
    args = parser.parse_args()
    overrides = dict(parse_assignment(s) for s in args.set)
    print(json.dumps(bench(args.agent, args.model, args.timesteps, args.envs, args.env_steps,
                           args.seed, overrides, profile=args.profile)))


if __name__ == "__main__":
    main()
