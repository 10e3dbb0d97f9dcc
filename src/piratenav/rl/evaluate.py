"""Evaluate a saved policy on fresh-seed episodes (§6.1 metrics).

Episode ``k`` of evaluation seed ``s`` is reset with :func:`piratenav.rl.envs.eval_seed` ``(s, k)``
— an odd number, while every training episode's seed is even — so evaluation never replays a
training episode. The env is built from the policy's own run config (its ``env`` group, e.g. the
action space it was trained with), optionally overridden.

Actions are sampled from the policy's Gaussian by default, as during training (the thesis's
success rates are training-time rates). ``deterministic=True`` acts with the mean instead; with
the drive tasks' forced-forward wheels (speed = |a|·8 rad/s) a policy whose wheel means sit
near 0 drives slowly that way, since the sampled |a| is what moves it.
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


def evaluate(agent: str, policy: str | Path | None = None, episodes: int = 200, seed: int = 0,
             deterministic: bool = False, env_overrides: dict[str, Any] | None = None,
             log: Callable[[str], Any] | None = None) -> dict[str, Any]:
    """Run ``episodes`` fresh-seed episodes of ``policy`` on ``agent``'s env; the §6.1 figures."""
    import gymnasium as gym
    import torch

    from piratenav.rl.envs import SeededEpisodes, eval_seed

    env_id = agent_task(agent).env_id
    if episodes < 1:
        raise InputError("--episodes", f"must be at least 1, got {episodes}")
    if seed < 0:
        raise InputError("--seed", f"must be >= 0, got {seed}")
    torch.set_num_threads(1)
    path, config = resolve_policy(agent, policy)
    env_kwargs = dict(config.env) if config is not None else {}
    env_kwargs.update(env_overrides or {})
    try:
        env = SeededEpisodes(gym.make(env_id, **env_kwargs), lambda k: eval_seed(seed, k))
    except InputError as err:
        raise InputError(f"env.{err.field}", err.message) from None
    model = load_model(path, config)
    if model.observation_space["state"].shape != env.observation_space["state"].shape:
        raise InputError("--policy", f"{path} expects state of shape "
                                     f"{model.observation_space['state'].shape}, the env gives "
                                     f"{env.observation_space['state'].shape} (action space?)")
    recurrent = hasattr(model.policy, "lstm_actor")
    rows: list[dict[str, Any]] = []
    t0 = time.monotonic()
    for k in range(episodes):
        obs, info = env.reset()
        state = None
        start = np.ones((1,), dtype=bool)
        total = 0.0
        length = 0
        while True:
            if recurrent:
                action, state = model.predict(obs, state=state, episode_start=start,
                                              deterministic=deterministic)
                start = np.zeros((1,), dtype=bool)
            else:
                action, _ = model.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            length += 1
            if terminated or truncated:
                break
        info["episode"] = {"r": total, "l": length}
        rows.append(episode_row(info, episode=k + 1, timestep=0, iteration=0, wall_time=0.0))
        if log is not None and ((k + 1) % 20 == 0 or k + 1 == episodes):
            done = sum(r["success"] for r in rows)
            log(f"{k + 1}/{episodes} episodes, {done} successes")
    env.close()
    result: dict[str, Any] = {"agent": agent, "policy": str(path), **summarise(rows),
                              "breakdown": breakdown(rows), "seed": seed,
                              "episode_seeds": f"2*(({seed}<<32)|k)+1, k=0..{episodes - 1}",
                              "deterministic": deterministic, "env": env_kwargs,
                              "wall_time": round(time.monotonic() - t0, 1)}
    return result
