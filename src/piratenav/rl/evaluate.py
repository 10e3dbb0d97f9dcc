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

Episodes spread over local worker processes or Ray tasks (:func:`run_job`) in pieces of
consecutive episode indices; rows are merged in episode order, and since each episode has its
own seed (the env's reset and a sampled policy's noise) the rows do not depend on the split.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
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
                 episodes: int, log: Callable[[str], Any] | None = None, first: int = 0
                 ) -> list[dict[str, Any]]:
    """``episodes`` episodes of ``act`` (``reset()`` before each); one §6.1 row per episode,
    numbered from ``first`` + 1."""
    rows: list[dict[str, Any]] = []
    for k in range(first, first + episodes):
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
        if log is not None and (len(rows) % 20 == 0 or len(rows) == episodes):
            done = sum(r["success"] for r in rows)
            log(f"{len(rows)}/{episodes} episodes, {done} successes")
    return rows


@dataclass(frozen=True)
class EvalJob:
    """Everything a worker needs to run evaluation episodes (picklable); ``token`` names the
    evaluation, so a worker builds its env and actor once for all its pieces."""

    token: str
    agent: str
    env_id: str
    path: Path
    config: RunConfig | None
    env_kwargs: dict[str, Any]
    seed: int
    deterministic: bool
    onnx: bool


#: A worker's env and actor, built on its first chunk and kept for the next ones.
_WORKER_CACHE: dict[str, tuple[Any, Callable[[], None], Callable[[dict[str, Any]], Any]]] = {}


def _build(job: EvalJob) -> tuple[Any, Callable[[], None], Callable[[dict[str, Any]], Any]]:
    """(env, reset, act) of ``job``: the env seeded per episode, the ONNX or torch actor."""
    import gymnasium as gym

    from piratenav.rl.envs import SeededEpisodes, eval_seed

    try:
        env = SeededEpisodes(gym.make(job.env_id, **job.env_kwargs),
                             lambda k: eval_seed(job.seed, k))
    except InputError as err:
        raise InputError(f"env.{err.field}", err.message) from None
    if job.onnx:
        from piratenav.rl.export import OnnxPolicy

        runner = OnnxPolicy(job.path)
        _check_state_shape("--onnx", job.path, tuple(runner.inputs["state"].shape[1:]), env)
        return env, runner.reset, runner.act
    import torch

    from piratenav.rl.export import load_obs_norm

    torch.set_num_threads(1)
    model = load_model(job.path, job.config)
    _check_state_shape("--policy", job.path, tuple(model.observation_space["state"].shape), env)
    reset, act = _torch_actor(model, job.deterministic, load_obs_norm(job.path))
    return env, reset, act


def run_chunk(job: EvalJob, start: int, count: int) -> list[dict[str, Any]]:
    """Episodes ``start`` .. ``start + count - 1`` of ``job`` (a worker's share). Each episode
    is reset with its own seed and, for a torch policy, the action noise is seeded from it
    too, so a row does not depend on which worker ran it or what ran before."""
    if job.token not in _WORKER_CACHE:
        _WORKER_CACHE.clear()
        _WORKER_CACHE[job.token] = _build(job)
    env, reset, act = _WORKER_CACHE[job.token]
    from piratenav.rl.envs import eval_seed

    env.episodes = start
    if job.onnx:
        reset_episode = reset
    else:
        import torch

        def reset_episode() -> None:
            torch.manual_seed(eval_seed(job.seed, env.episodes - 1))
            reset()

    return run_episodes(env, reset_episode, act, count, first=start)


def default_workers(episodes: int) -> int:
    """Local worker processes by default: every core, at most one per episode."""
    return max(1, min(os.cpu_count() or 1, episodes))


def chunks(episodes: int, workers: int) -> list[tuple[int, int]]:
    """(start, count) pieces: about four per worker, so a slow piece does not idle the rest."""
    size = max(1, -(-episodes // (4 * workers)))
    return [(k, min(size, episodes - k)) for k in range(0, episodes, size)]


def spread(fn: Callable[..., list[Any]], pieces: list[tuple[Any, ...]], workers: int = 1,
           address: str | None = None, done: Callable[[list[Any]], None] | None = None
           ) -> list[Any]:
    """``fn(*piece)`` for every piece, concatenated in piece order: here (``workers`` 1), in
    ``workers`` local processes (forkserver), or as Ray tasks on the cluster at ``address``
    (the same connection as tuning, :func:`piratenav.rl.tune.cluster.init_ray`). ``done``
    sees each piece's list as it finishes. ``fn`` must be importable by name."""
    results: dict[int, list[Any]] = {}

    def finish(i: int, out: list[Any]) -> None:
        results[i] = out
        if done is not None:
            done(out)

    if address is None and workers == 1:
        for i, piece in enumerate(pieces):
            finish(i, fn(*piece))
    elif address is not None:
        import ray

        from piratenav.rl.tune.cluster import init_ray

        started = init_ray(address, verbose=False)
        try:
            task = ray.remote(num_cpus=1)(fn)
            refs = {task.remote(*piece): i for i, piece in enumerate(pieces)}
            pending = list(refs)
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                finish(refs[ready[0]], ray.get(ready[0]))
        finally:
            if started:
                ray.shutdown()
    else:
        context = multiprocessing.get_context("forkserver")
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            futures = {pool.submit(fn, *piece): i for i, piece in enumerate(pieces)}
            for future in as_completed(futures):
                finish(futures[future], future.result())
    return [x for i in range(len(pieces)) for x in results[i]]


def run_job(job: EvalJob, episodes: int, workers: int = 1, address: str | None = None,
            log: Callable[[str], Any] | None = None) -> list[dict[str, Any]]:
    """The rows of episodes 0 .. ``episodes`` − 1 of ``job``, in episode order, spread over
    ``workers`` processes or the Ray cluster at ``address`` (:func:`spread`)."""
    seen: list[dict[str, Any]] = []

    def progress(rows: list[dict[str, Any]]) -> None:
        seen.extend(rows)
        if log is not None:
            log(f"{len(seen)}/{episodes} episodes, {sum(r['success'] for r in seen)} successes")

    pieces = [(job, start, count) for start, count in chunks(episodes, workers)]
    return spread(run_chunk, pieces, workers, address, progress)


def evaluate(agent: str, policy: str | Path | None = None, episodes: int = 200, seed: int = 0,
             deterministic: bool = False, env_overrides: dict[str, Any] | None = None,
             log: Callable[[str], Any] | None = None, onnx: str | Path | None = None,
             workers: int | None = 1, address: str | None = None, keep_rows: bool = False
             ) -> dict[str, Any]:
    """Run ``episodes`` fresh-seed episodes of ``policy`` on ``agent``'s env; the §6.1 figures.

    With ``onnx`` (a file of :func:`piratenav.rl.export.export_onnx`) the actions come from
    onnxruntime instead, without torch; an exported policy acts with its mean, so the result
    is ``deterministic``. The env is then built from the run config stored in the file.

    ``workers`` local processes (``None``: :func:`default_workers`) or Ray tasks on the cluster
    at ``address`` share the episodes; every episode has its own seed, so the figures are the
    same whatever the split. ``keep_rows`` adds each episode's row (``rows``).
    """
    env_id = agent_task(agent).env_id
    if episodes < 1:
        raise InputError("--episodes", f"must be at least 1, got {episodes}")
    if seed < 0:
        raise InputError("--seed", f"must be >= 0, got {seed}")
    if workers is not None and workers < 1:
        raise InputError("--workers", f"must be at least 1, got {workers}")
    workers = default_workers(episodes) if workers is None else min(workers, episodes)
    if onnx is not None:
        from piratenav.rl.export import OnnxPolicy

        if policy is not None:
            raise InputError("--onnx", "runs the exported file; give --policy or --onnx, not both")
        runner = OnnxPolicy(onnx)
        if runner.agent is not None and runner.agent != agent:
            raise InputError("--onnx", f"{onnx} is a {runner.agent} policy, not {agent}")
        path, config, deterministic = Path(onnx), runner.config, True
    else:
        path, config = resolve_policy(agent, policy)
    env_kwargs = dict(config.env) if config is not None else {}
    env_kwargs.update(env_overrides or {})
    job = EvalJob(f"{os.getpid()}-{time.time_ns()}", agent, env_id, path, config, env_kwargs,
                  seed, deterministic, onnx is not None)
    # a bad model, env option or state shape: one line here, before any worker starts
    env, _, _ = _WORKER_CACHE[job.token] = _build(job)
    success_rule = str(getattr(env.unwrapped.config, "success_rule", "held"))
    t0 = time.monotonic()
    rows = run_job(job, episodes, workers, address, log)
    env.close()
    _WORKER_CACHE.clear()
    result: dict[str, Any] = {"agent": agent, "policy": str(path), **summarise(rows),
                              "breakdown": breakdown(rows), "seed": seed,
                              "episode_seeds": f"2*(({seed}<<32)|k)+1, k=0..{episodes - 1}",
                              "deterministic": deterministic, "success_rule": success_rule,
                              "env": env_kwargs,
                              "workers": workers if address is None else f"ray:{address}",
                              "wall_time": round(time.monotonic() - t0, 1)}
    if onnx is not None:
        result["runtime"] = "onnxruntime"
    if keep_rows:
        result["rows"] = rows
    return result
