"""Evaluate a saved policy on fresh-seed episodes (§6.1 metrics).

Episode ``k`` of evaluation seed ``s`` is reset with :func:`piratenav.rl.envs.eval_seed` ``(s, k)``
— an odd number, while every training episode's seed is even — so evaluation never replays a
training episode. The env is built from the policy's own run config (its ``env`` group, e.g. the
action space it was trained with), optionally overridden.

Actions are sampled from the policy's Gaussian by default, as during training (the thesis's
success rates are training-time rates). ``deterministic=True`` acts with the mean instead; with
the drive tasks' forced-forward wheels (speed = |a|·8 rad/s) a policy whose wheel means sit
near 0 drives slowly that way, since the sampled |a| is what moves it.

``onnx=FILE`` evaluates an exported policy (:mod:`piratenav.rl.export`) through onnxruntime on
the CPU instead: no torch call on the action path, the mean action, the same summary.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from piratenav.errors import InputError
from piratenav.rl.config import RunConfig
from piratenav.rl.metrics import breakdown, episode_row, summarise
from piratenav.tasks import agent_task


def _config_near(path: Path) -> RunConfig | None:
    """The run config saved with a model: ``config.json`` / ``card.json`` beside it or in a
    parent (a checkpoint lies two levels below its run)."""
    for folder in (path.parent, path.parent.parent, path.parent.parent.parent):
        for name in ("config.json", "card.json"):
            f = folder / name
            if f.is_file():
                data = json.loads(f.read_text(encoding="utf-8"))
                data = data.get("config", data)
                try:
                    return RunConfig(**data)
                except Exception:  # noqa: BLE001 - not a run config; keep looking
                    continue
    return None


def resolve_policy(agent: str, policy: str | Path | None) -> tuple[Path, RunConfig | None]:
    """(model zip, its run config) for ``policy``: None = the shipped one, a run or shipped
    directory (its ``model.zip``), or a ``.zip`` file."""
    if policy is None:
        from piratenav.policies import shipped_policy

        path = shipped_policy(agent)
    else:
        path = Path(policy)
        if path.is_dir():
            path = path / "model.zip"
        if not path.is_file():
            raise InputError("--policy", f"no model at {path}")
    config = _config_near(path)
    if config is not None and config.agent != agent:
        raise InputError("--policy", f"{path} is a {config.agent} policy, not {agent}")
    return path, config


def load_model(path: Path, config: RunConfig | None) -> Any:
    """Load a PPO or RecurrentPPO model zip on the CPU."""
    import zipfile

    if config is not None and config.policy.model == "lstm":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO.load(str(path), device="cpu")
    from stable_baselines3 import PPO

    try:
        return PPO.load(str(path), device="cpu")
    except (ValueError, KeyError, zipfile.BadZipFile) as err:
        try:
            from sb3_contrib import RecurrentPPO

            return RecurrentPPO.load(str(path), device="cpu")
        except Exception:  # noqa: BLE001
            raise InputError("--policy", f"{path}: not a PPO model ({err})") from None


def _check_state_shape(field: str, source: Path, expects: tuple[int, ...], env: Any) -> None:
    gives = tuple(env.observation_space["state"].shape)
    if tuple(expects) != gives:
        raise InputError(field, f"{source} expects state of shape {tuple(expects)}, the env "
                                f"gives {gives} (action space?)")


def _torch_actor(model: Any, deterministic: bool, norm: Any | None
                 ) -> tuple[Callable[[], None], Callable[[dict[str, Any]], Any]]:
    """(reset, act) of a loaded SB3 model, carrying a recurrent policy's LSTM state."""
    from piratenav.rl.export import normalize_obs

    recurrent = hasattr(model.policy, "lstm_actor")
    memory: dict[str, Any] = {}

    def reset() -> None:
        memory.update(state=None, start=np.ones((1,), dtype=bool))

    def act(obs: dict[str, Any]) -> Any:
        obs = normalize_obs(norm, obs)
        if not recurrent:
            return model.predict(obs, deterministic=deterministic)[0]
        action, memory["state"] = model.predict(obs, state=memory["state"],
                                                episode_start=memory["start"],
                                                deterministic=deterministic)
        memory["start"] = np.zeros((1,), dtype=bool)
        return action

    return reset, act


def run_episodes(env: Any, reset: Callable[[], None], act: Callable[[dict[str, Any]], Any],
                 episodes: int, log: Callable[[str], Any] | None = None) -> list[dict[str, Any]]:
    """``episodes`` episodes of ``act`` (``reset()`` before each); one §6.1 row per episode."""
    rows: list[dict[str, Any]] = []
    for k in range(episodes):
        obs, info = env.reset()
        reset()
        total = 0.0
        length = 0
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += float(reward)
            length += 1
            if terminated or truncated:
                break
        info["episode"] = {"r": total, "l": length}
        rows.append(episode_row(info, episode=k + 1, timestep=0, iteration=0, wall_time=0.0))
        if log is not None and ((k + 1) % 20 == 0 or k + 1 == episodes):
            done = sum(r["success"] for r in rows)
            log(f"{k + 1}/{episodes} episodes, {done} successes")
    return rows


def evaluate(agent: str, policy: str | Path | None = None, episodes: int = 200, seed: int = 0,
             deterministic: bool = False, env_overrides: dict[str, Any] | None = None,
             log: Callable[[str], Any] | None = None, onnx: str | Path | None = None
             ) -> dict[str, Any]:
    """Run ``episodes`` fresh-seed episodes of ``policy`` on ``agent``'s env; the §6.1 figures.

    With ``onnx`` (a file of :func:`piratenav.rl.export.export_onnx`) the actions come from
    onnxruntime instead, without torch; an exported policy acts with its mean, so the result
    is ``deterministic``. The env is then built from the run config stored in the file.
    """
    import gymnasium as gym

    from piratenav.rl.envs import SeededEpisodes, eval_seed

    env_id = agent_task(agent).env_id
    if episodes < 1:
        raise InputError("--episodes", f"must be at least 1, got {episodes}")
    if seed < 0:
        raise InputError("--seed", f"must be >= 0, got {seed}")
    if onnx is not None:
        from piratenav.rl.export import OnnxPolicy

        if policy is not None:
            raise InputError("--onnx", "runs the exported file; give --policy or --onnx, not both")
        runner = OnnxPolicy(onnx)
        if runner.agent is not None and runner.agent != agent:
            raise InputError("--onnx", f"{onnx} is a {runner.agent} policy, not {agent}")
        path, config, deterministic = Path(onnx), runner.config, True
    else:
        import torch

        torch.set_num_threads(1)
        path, config = resolve_policy(agent, policy)
    env_kwargs = dict(config.env) if config is not None else {}
    env_kwargs.update(env_overrides or {})
    try:
        env = SeededEpisodes(gym.make(env_id, **env_kwargs), lambda k: eval_seed(seed, k))
    except InputError as err:
        raise InputError(f"env.{err.field}", err.message) from None
    if onnx is not None:
        _check_state_shape("--onnx", path, tuple(runner.inputs["state"].shape[1:]), env)
        reset, act = runner.reset, runner.act
    else:
        from piratenav.rl.export import load_obs_norm

        model = load_model(path, config)
        _check_state_shape("--policy", path, tuple(model.observation_space["state"].shape), env)
        reset, act = _torch_actor(model, deterministic, load_obs_norm(path))
    t0 = time.monotonic()
    rows = run_episodes(env, reset, act, episodes, log)
    env.close()
    result: dict[str, Any] = {"agent": agent, "policy": str(path), **summarise(rows),
                              "breakdown": breakdown(rows), "seed": seed,
                              "episode_seeds": f"2*(({seed}<<32)|k)+1, k=0..{episodes - 1}",
                              "deterministic": deterministic, "env": env_kwargs,
                              "wall_time": round(time.monotonic() - t0, 1)}
    if onnx is not None:
        result["runtime"] = "onnxruntime"
    return result
