"""Train a sub-policy with SB3 PPO (sb3-contrib RecurrentPPO for the LSTM model).

A run directory holds::

    config.json           the RunConfig (flat keys: ``config.flat()``)
    episodes.csv          one row per finished training episode (piratenav.rl.metrics.COLUMNS)
    checkpoints/
      latest.json         {"dir": "ckpt-000040960", "timesteps": 40960}  (os.replace'd)
      ckpt-000040960/     model.zip, vecnormalize.pkl (if used), state.json
    logs/session-N/       SB3's progress.csv and TensorBoard events of the N-th session
    model.zip             the final model (+ vecnormalize.pkl), summary.json

Checkpoints are written into a temporary folder, renamed into place, and only then named in
``latest.json`` (written to a temporary file and ``os.replace``'d), so a run killed at any moment
leaves its last complete checkpoint; :func:`train` with ``resume=True`` continues from it (the
episode log is cut back to the checkpoint's step count).
"""

from __future__ import annotations

import csv
import json
import logging
import os
import platform
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from piratenav.errors import InputError
from piratenav.io import atomic_write_text
from piratenav.rl.config import (
    SB3_MAX_LAMBDA,
    RunConfig,
    gae_lambda_report,
    load_config,
    sb3_gae_lambda,
)
from piratenav.rl.metrics import COLUMNS, episode_row, format_row, read_episodes, summarise

# Idle OpenMP threads sleep instead of spinning: a spinning pool on shared or busy cores stalls at
# every barrier (measured 2-7x slower updates at two threads on two loaded cores; sleeping: no
# slower than one thread). libgomp reads this once, when torch is first imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

if TYPE_CHECKING:
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

LOG = logging.getLogger("piratenav.rl")
CONFIG = "config.json"
EPISODES = "episodes.csv"
CHECKPOINTS = "checkpoints"
LATEST = "latest.json"


def machine() -> str:
    """A one-line description of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def latest_checkpoint(run_dir: Path) -> tuple[Path, dict[str, Any]] | None:
    """The newest complete checkpoint of a run and its ``state.json``, or None."""
    pointer = run_dir / CHECKPOINTS / LATEST
    if not pointer.exists():
        return None
    ref = json.loads(pointer.read_text(encoding="utf-8"))
    ckpt = run_dir / CHECKPOINTS / ref["dir"]
    state = json.loads((ckpt / "state.json").read_text(encoding="utf-8"))
    return ckpt, state


def algorithm_class(config: RunConfig) -> type[OnPolicyAlgorithm]:
    """The SB3 algorithm class that trains ``config``: sb3-contrib's ``RecurrentPPO`` for
    ``policy.model=lstm``, SB3's ``PPO`` otherwise."""
    if config.policy.model == "lstm":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO  # type: ignore[no-any-return]
    from stable_baselines3 import PPO

    return PPO


def hyperparameters(config: RunConfig) -> dict[str, Any]:
    """The keyword arguments ``config.ppo`` gives the algorithm's constructor (or, as
    ``custom_objects`` of ``load``, a saved model, so a restored model runs under *these* values).

    ``log_std_init`` is not among them: it belongs to the policy (see
    :func:`piratenav.rl.policies.policy_spec`). λ is :func:`~piratenav.rl.config.sb3_gae_lambda`
    of the configured one; one log line says so when that clips it.
    """
    p = config.ppo
    gae_lambda = sb3_gae_lambda(p.gae_lambda)
    if gae_lambda != p.gae_lambda:
        LOG.warning("ppo.gae_lambda=%g: SB3 is given %g (its GAE assumes lambda <= %g)",
                    p.gae_lambda, gae_lambda, SB3_MAX_LAMBDA)
    return {"learning_rate": p.learning_rate, "n_steps": p.n_steps, "batch_size": p.batch_size,
            "n_epochs": p.n_epochs, "gamma": p.gamma, "gae_lambda": gae_lambda,
            "clip_range": p.clip_range, "ent_coef": p.ent_coef, "vf_coef": p.vf_coef,
            "max_grad_norm": p.max_grad_norm, "target_kl": p.target_kl}


def new_model(config: RunConfig, venv: Any, verbose: int = 0) -> OnPolicyAlgorithm:
    """A fresh model of ``config`` on ``venv``: its algorithm, policy model
    (:func:`~piratenav.rl.policies.policy_spec`), hyperparameters, seed and device."""
    from piratenav.rl.policies import policy_spec

    policy, policy_kwargs = policy_spec(config.policy, config.ppo.log_std_init)
    return algorithm_class(config)(policy, venv, policy_kwargs=policy_kwargs,
                                   seed=config.train.seed, device=config.train.device,
                                   verbose=verbose, **hyperparameters(config))


def update_threads(config: RunConfig) -> int:
    """Torch threads of the PPO update: ``train.update_threads``, or (0) one per env worker —
    the workers idle while the learner updates — at most the machine's cores."""
    if config.train.update_threads:
        return config.train.update_threads
    return max(1, min(config.train.n_envs, os.cpu_count() or 1))


def rollout_threads(config: RunConfig) -> int:
    """Torch threads of rollout inference: ``train.torch_threads`` (0: as many as cores)."""
    return config.train.torch_threads or max(1, os.cpu_count() or 1)


def thread_switch(rollout: int, update: int) -> Any:
    """An SB3 callback that runs the rollout with ``rollout`` torch threads and each PPO update
    with ``update`` (restoring ``rollout`` when training ends)."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    class ThreadSwitch(BaseCallback):
        def _on_rollout_start(self) -> None:
            torch.set_num_threads(rollout)

        def _on_rollout_end(self) -> None:
            torch.set_num_threads(update)

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            torch.set_num_threads(rollout)

    return ThreadSwitch()


def critic_parameters(policy: Any) -> set[str]:
    """Names of the parameters only the value function uses (its own layers; a features
    extractor shared with the actor is not among them)."""
    return {n for n, _ in policy.named_parameters()
            if n.startswith(("value_net.", "mlp_extractor.value_net.", "vf_features_extractor.",
                             "lstm_critic."))}


def critic_warmup(until: int) -> Any:
    """An SB3 callback that freezes every parameter but the value function's
    (:func:`critic_parameters`) for the updates of the first ``until`` timesteps
    (``train.critic_warmup``), then thaws them."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CriticWarmup(BaseCallback):
        def _set(self) -> None:
            frozen = self.model.num_timesteps <= until
            critic = critic_parameters(self.model.policy)
            for name, p in self.model.policy.named_parameters():
                p.requires_grad_(name in critic or not frozen)

        def _on_rollout_end(self) -> None:
            self._set()

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            for p in self.model.policy.parameters():
                p.requires_grad_(True)

    return CriticWarmup()


@dataclass
class TrainResult:
    """What :func:`train` returns: the run, its step count and wall time (all sessions), the
    training episodes logged, whether the success-rate target stopped it, and ``summary.json``."""

    run_dir: Path
    timesteps: int
    wall_time: float
    episodes: int
    stopped_early: bool
    summary: dict[str, Any]


def _callbacks(run_dir: Path, config: RunConfig, state: dict[str, Any], t0: float) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class RunCallback(BaseCallback):
        """Episode log, TensorBoard success rate, checkpoints, early stop."""

        def __init__(self) -> None:
            super().__init__()
            self.state = state
            self.window: list[bool] = list(state.pop("_window", []))
            self.fh: Any = None
            self.writer: Any = None
            self.last_ckpt = int(state["timesteps"])
            self.stopped = False

        def wall(self) -> float:
            return float(self.state["wall_time_before"]) + time.monotonic() - t0

        def _on_training_start(self) -> None:
            path = run_dir / EPISODES
            new = not path.exists()
            self.fh = open(path, "a", newline="", encoding="utf-8")
            self.writer = csv.writer(self.fh)
            if new:
                self.writer.writerow(COLUMNS)
                self.fh.flush()

        def _on_rollout_start(self) -> None:
            # after the previous iteration's update: a consistent point to checkpoint at
            if self.num_timesteps - self.last_ckpt >= config.train.checkpoint_every:
                self.checkpoint()

        def _on_step(self) -> bool:
            finished = [info for info in self.locals.get("infos", []) if "episode" in info]
            if not finished:
                return not self.stopped
            iteration = self.num_timesteps // (config.ppo.n_steps * config.train.n_envs)
            for info in finished:
                self.state["episodes"] += 1
                row = episode_row(info, episode=self.state["episodes"], timestep=self.num_timesteps,
                                  iteration=iteration, wall_time=round(self.wall(), 2))
                self.writer.writerow(format_row(row))
                self.window.append(bool(row["success"]))
                del self.window[:-config.train.success_window]
                rate = sum(self.window) / len(self.window)
                self.logger.record("rollout/success_rate", rate)
                self.logger.record("rollout/distance", row["distance"])
                target = config.train.stop_success_rate
                if (target > 0 and len(self.window) >= config.train.success_window
                        and rate >= target):
                    self.stopped = True
            self.fh.flush()
            return not self.stopped

        def checkpoint(self) -> None:
            save_checkpoint(run_dir, self.model, self.state, self.wall(), self.window, config)
            self.last_ckpt = self.num_timesteps

        def _on_training_end(self) -> None:
            if self.fh is not None:
                self.fh.close()

    return RunCallback()


def save_checkpoint(run_dir: Path, model: Any, state: dict[str, Any], wall: float,
                    window: list[bool], config: RunConfig) -> Path:
    """Write a complete checkpoint and point ``latest.json`` at it (see the module doc)."""
    root = run_dir / CHECKPOINTS
    root.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    name = f"ckpt-{steps:012d}"
    tmp = root / f".tmp-{name}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    model.save(tmp / "model.zip")
    venv = model.get_env()
    from stable_baselines3.common.vec_env import VecNormalize

    norm = venv if isinstance(venv, VecNormalize) else None
    while norm is None and hasattr(venv, "venv"):
        venv = venv.venv
        norm = venv if isinstance(venv, VecNormalize) else None
    if norm is not None:
        norm.save(str(tmp / "vecnormalize.pkl"))
    st = {k: v for k, v in state.items() if not k.startswith("_")}
    st.update(timesteps=steps, wall_time=round(wall, 3), _window=window[-config.train.success_window:])
    with open(tmp / "state.json", "w", encoding="utf-8") as fh:
        json.dump(st, fh)
        fh.flush()
        os.fsync(fh.fileno())
    final = root / name
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    atomic_write_text(root / LATEST, json.dumps({"dir": name, "timesteps": steps}))
    kept = sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith("ckpt-"))
    for old in kept[:-config.train.keep_checkpoints]:
        shutil.rmtree(old, ignore_errors=True)
    for stale in root.glob(".tmp-*"):
        if stale != tmp:
            shutil.rmtree(stale, ignore_errors=True)
    return final


def _truncate_episodes(run_dir: Path, timesteps: int) -> int:
    """Drop log rows past a checkpoint (and a torn last line); returns the rows kept."""
    path = run_dir / EPISODES
    if not path.exists():
        return 0
    rows = [r for r in read_episodes(path) if r["timestep"] <= timesteps]
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(format_row(r))
    os.replace(tmp, path)
    return len(rows)


def train(config: RunConfig | None, run_dir: str | Path, resume: bool = False,
          timesteps: int | None = None, progress: bool = True, verbose: int = 0,
          callbacks: list[Any] | None = None) -> TrainResult:
    """Train (or, with ``resume``, continue) the run in ``run_dir``; see the module doc.

    ``timesteps`` (when given) replaces ``config.train.timesteps`` — with ``resume`` it extends
    or shortens the run's total. ``callbacks`` (SB3 callbacks) run after the run's own.
    """
    import torch
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    from piratenav.rl.envs import MAX_RESUMES, make_train_vec_env

    t0 = time.monotonic()
    run_dir = Path(run_dir)
    found = None
    if resume:
        if not (run_dir / CONFIG).exists():
            raise InputError("--resume", f"{run_dir} is not a run directory (no {CONFIG})")
        saved = load_config(run_dir / CONFIG, field="--resume")
        if config is not None and config != saved:
            raise InputError("--resume", "takes the run's saved config; drop the other options")
        config = saved
        found = latest_checkpoint(run_dir)
    elif config is None:
        raise InputError("config", "a config is needed to start a run")
    elif (run_dir / CONFIG).exists() and latest_checkpoint(run_dir) is not None:
        raise InputError("--out", f"{run_dir} already holds a run; resume it with --resume "
                                  f"{run_dir} or choose another --out")
    if timesteps is not None:
        config = config.model_copy(update={"train": config.train.model_copy(
            update={"timesteps": int(timesteps)})})
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(run_dir / CONFIG, config.to_json() + "\n")

    if found is not None:
        ckpt, state = found
        state["resume"] = int(state.get("resume", 0)) + 1
        state["wall_time_before"] = float(state["wall_time"])
        state["episodes"] = _truncate_episodes(run_dir, int(state["timesteps"]))
    else:
        ckpt = None
        state = {"timesteps": 0, "episodes": 0, "resume": 0, "wall_time_before": 0.0,
                 "seed": config.train.seed, "machine": machine()}
        if (run_dir / EPISODES).exists():
            (run_dir / EPISODES).unlink()
    if state["resume"] >= MAX_RESUMES:
        raise InputError("--resume", f"a run can be resumed at most {MAX_RESUMES - 1} times")

    torch.set_num_threads(rollout_threads(config))
    venv = make_train_vec_env(config.env_id, config.env, config.train.n_envs, config.train.seed,
                              int(state["resume"]))
    if config.train.normalize_reward:
        if ckpt is not None and (ckpt / "vecnormalize.pkl").exists():
            venv = VecNormalize.load(str(ckpt / "vecnormalize.pkl"), venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=config.ppo.gamma)
    if ckpt is not None:
        model = algorithm_class(config).load(str(ckpt / "model.zip"), env=venv,
                                             device=config.train.device,
                                             custom_objects=hyperparameters(config))
        model.num_timesteps = int(state["timesteps"])
    else:
        model = new_model(config, venv, verbose)
        if config.train.init_from or config.train.demos:
            from piratenav.rl.curriculum import warm_start

            try:
                state["bc"] = warm_start(model, venv, config)
            except BaseException:
                venv.close()
                raise
    session = run_dir / "logs" / f"session-{state['resume']}"
    model.set_logger(configure(str(session), ["csv", "tensorboard"] + (["stdout"] if verbose else [])))
    callback = _callbacks(run_dir, config, state, t0)
    from stable_baselines3.common.callbacks import CallbackList

    run_callbacks = CallbackList([callback, thread_switch(rollout_threads(config),
                                                          update_threads(config)),
                                  *([critic_warmup(config.train.critic_warmup)]
                                    if config.train.critic_warmup else []),
                                  *(callbacks or [])])
    remaining = config.train.timesteps - int(state["timesteps"])
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=run_callbacks, reset_num_timesteps=False,
                        progress_bar=progress, tb_log_name="tb")
        else:  # train.timesteps=0: only the starting model (carried, cloned) is saved
            callback.init_callback(model)
        if int(model.num_timesteps) > callback.last_ckpt or ckpt is None:
            callback.checkpoint()
        tmp = run_dir / f".model.zip.tmp-{os.getpid()}"
        model.save(tmp)
        os.replace(tmp, run_dir / "model.zip")
        if isinstance(venv, VecNormalize):
            tmp = run_dir / f".vecnormalize.pkl.tmp-{os.getpid()}"
            venv.save(str(tmp))
            os.replace(tmp, run_dir / "vecnormalize.pkl")
    finally:
        venv.close()
    wall = callback.wall()
    rows = read_episodes(run_dir / EPISODES) if (run_dir / EPISODES).exists() else []
    summary = {"agent": config.agent, "timesteps": int(model.num_timesteps),
               "wall_time": round(wall, 1), "stopped_early": callback.stopped,
               "sessions": int(state["resume"]) + 1, "machine": state.get("machine", machine()),
               "gae_lambda": gae_lambda_report(config), "training": summarise(rows)}
    if state.get("bc") is not None:  # cloned demonstrations: the last epoch's losses
        summary["bc"] = {k: round(float(v), 4) for k, v in state["bc"].items()}
    atomic_write_text(run_dir / "summary.json", json.dumps(summary, indent=1) + "\n")
    return TrainResult(run_dir, int(model.num_timesteps), wall, len(rows), callback.stopped, summary)
