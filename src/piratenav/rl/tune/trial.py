"""One PBT member: the Ray Tune function trainable, its SB3 model and its checkpoints (thesis
§5.4).

A trial trains one PPO iteration at a time with its env kept alive in between and reports after
each; at every perturbation boundary and every ``checkpoint_interval`` iterations it saves its
model (and VecNormalize statistics) in the trainer's run layout (:mod:`piratenav.rl.train`). Any
start of a trial — a fresh one, a clone, a crash retry, a resumed run — restores the checkpoint
Ray hands it (:func:`ray.tune.get_checkpoint`): a clone its donor's, a retry its own last one.

It builds on the trainer's public pieces (``algorithm_class``, ``hyperparameters``,
``save_checkpoint``, ``latest_checkpoint``, ``make_train_vec_env``, ``new_model``) instead of
calling :func:`piratenav.rl.train.train`: PBT needs one iteration at a time with the env kept
alive in between, and a restore that applies *new* hyperparameters to someone else's weights
(:func:`build_model`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

from piratenav.rl.config import RunConfig, gae_lambda_report, sb3_value
from piratenav.rl.tune.settings import (
    METRIC,
    SMOOTH_EPISODES,
    TIME_ATTR,
    finite_mean,
    trial_index,
    trial_run_config,
)


def inject_fault(fault: dict[str, Any] | None, index: int, iteration: int, trial_id: str) -> None:
    """The test hook ``TuneSettings.fault``: trial ``fault["trial_index"]`` dies once, before
    training ``fault["iteration"]``, writing ``fault["marker"]`` first so its retry goes on.
    ``fault["kind"]`` ``"exit"`` ends the worker process at once (as a kill would), else the
    trial raises."""
    if (not fault or fault.get("trial_index") != index or fault.get("iteration") != iteration
            or Path(fault["marker"]).exists()):
        return
    Path(fault["marker"]).write_text(f"{trial_id} {iteration}\n", encoding="utf-8")
    if fault.get("kind") == "exit":
        os._exit(17)
    raise RuntimeError(f"injected fault in trial {trial_id} at iteration {iteration}")


def latest_checkpoint_state(run_dir: Path) -> dict[str, Any]:
    """``state.json`` of the newest checkpoint of a trainer-layout run directory ({} if none)."""
    from piratenav.rl.train import latest_checkpoint

    found = latest_checkpoint(run_dir)
    return dict(found[1]) if found is not None else {}


def build_model(config: RunConfig, session: int = 0, checkpoint: Path | None = None
                ) -> tuple[Any, Any, dict[str, Any]]:
    """(model, vec env, checkpoint state) for ``config``; from the trainer-layout run directory
    ``checkpoint`` when given, whose weights (and VecNormalize statistics) are loaded under
    ``config``'s hyperparameters. ``session`` selects a fresh stream of episode seeds."""
    import torch
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize

    from piratenav.rl.envs import make_train_vec_env
    from piratenav.rl.train import algorithm_class, hyperparameters, latest_checkpoint, new_model

    torch.set_num_threads(config.train.torch_threads or max(1, os.cpu_count() or 1))
    found = latest_checkpoint(checkpoint) if checkpoint is not None else None
    if checkpoint is not None and found is None:
        raise FileNotFoundError(f"no checkpoint in {checkpoint}")
    # a Ray worker runs threads of its own: forking it is unsafe
    venv = make_train_vec_env(config.env_id, config.env, config.train.n_envs, config.train.seed,
                              session, start_method="forkserver")
    state: dict[str, Any] = {}
    try:
        if config.train.normalize_reward:
            if found is not None and (found[0] / "vecnormalize.pkl").exists():
                venv = VecNormalize.load(str(found[0] / "vecnormalize.pkl"), venv)
                venv.training = True
                venv.gamma = config.ppo.gamma  # a clone may discount differently
            else:
                venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=config.ppo.gamma)
        algo = algorithm_class(config)
        if found is not None:
            ckpt, state = found
            model = algo.load(str(ckpt / "model.zip"), env=venv, device=config.train.device,
                              custom_objects=hyperparameters(config))
            model.num_timesteps = int(state["timesteps"])
            model.set_random_seed(config.train.seed * 4099 + session)
        else:
            model = new_model(config, venv)
    except BaseException:
        venv.close()
        raise
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model, venv, state


def save_run_checkpoint(dest: Path, model: Any, config: RunConfig, state: dict[str, Any]) -> Path:
    """A trainer-layout run directory in ``dest`` (``config.json`` + one checkpoint): what a
    trial reports to Tune, what a clone restores and what ``piratenav train --resume`` takes."""
    from piratenav.rl.train import CONFIG, atomic_write_text, save_checkpoint

    dest.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dest / CONFIG, config.to_json() + "\n")
    save_checkpoint(dest, model, dict(state), float(state.get("wall_time", 0.0)), [], config)
    return dest


def policy_fingerprint(state_dict: dict[str, Any]) -> str:
    """SHA-256 over a policy's tensors (names and bytes, in order)."""
    h = hashlib.sha256()
    for name, tensor in state_dict.items():
        h.update(name.encode())
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def _episode_collector() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Episodes(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[tuple[float, int, bool, float]] = []

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if ep is not None:
                    self.rows.append((float(ep["r"]), int(ep["l"]), bool(info.get("success")),
                                      float(info.get("distance", math.nan))))
            return True

    return Episodes()


def pbt_trial(config: dict[str, Any]) -> None:
    """Ray Tune function trainable: one PBT member, one ``tune.report`` per PPO iteration."""
    from ray import tune

    s = config["_tune"]
    space_keys = list(s["space"])
    hp = {k: config[k] for k in space_keys}
    trial_id = tune.get_context().get_trial_id()
    index = trial_index(trial_id)
    #: this start of the trial (a fresh one, a clone, a pause, a crash retry or a resume)
    session = uuid.uuid4().hex[:8]
    run_config = trial_run_config(s["agent"], s["overrides"], hp, s["seed"] + index,
                                  torch_threads=s["cpus_per_trial"], base=s.get("config"))

    restored = tune.get_checkpoint()
    restored_from, restored_iteration, restored_sha = "", 0, ""
    if restored is not None:
        with restored.as_directory() as d:
            probe = latest_checkpoint_state(Path(d))
            restored_iteration = int(probe.get("iteration", 0))
            # episode seeds: the trial's own seed and the iteration it restarts at select a
            # stream no other start of this trial used (a crash retry replays the same one)
            model, venv, state = build_model(run_config, min(restored_iteration, 4095), Path(d))
        restored_from = str(state.get("trial_id", ""))
        params = model.policy.state_dict()
        restored_sha = policy_fingerprint(params)
        if s.get("record_restores"):
            import torch

            rec = Path(s["record_restores"])
            rec.mkdir(parents=True, exist_ok=True)
            torch.save({k: v.detach().clone() for k, v in params.items()},
                       rec / f"{trial_id}-{session}.pt")
            (rec / f"{trial_id}-{session}.json").write_text(json.dumps(
                {"trial": trial_id, "from": restored_from, "iteration": restored_iteration,
                 "sha": restored_sha, "hp": hp, "session": session}) + "\n", encoding="utf-8")
    else:
        model, venv, state = build_model(run_config, 0)
    iteration = int(state.get("iteration", 0))
    episodes_total = int(state.get("episodes", 0))
    wall_before = float(state.get("wall_time", 0.0))
    t_session = time.monotonic()
    steps_per_iter = run_config.ppo.n_steps * run_config.train.n_envs
    period, every, last = s["perturbation_interval"], s["checkpoint_interval"], s["iterations"]
    fault = s.get("fault")
    smooth = int(s.get("smooth_episodes", SMOOTH_EPISODES))
    # (reward, success) of the lineage's most recent episodes, carried through checkpoints
    recent: list[list[float]] = [list(e) for e in state.get("recent_episodes", [])][-smooth:]
    hp_report = {k: hp[k] for k in space_keys}
    hp_report.update({f"sb3.{k.split('.', 1)[1]}": sb3_value(k, v) for k, v in hp.items()})
    # λ configured and as SB3 gets it, searched or not
    lam = gae_lambda_report(run_config)
    hp_report.update({"ppo.gae_lambda": lam["configured"], "sb3.gae_lambda": lam["sb3"]})
    collector = _episode_collector()
    try:
        while iteration < last:
            inject_fault(fault, index, iteration + 1, trial_id)
            t0 = time.monotonic()
            collector.rows = []
            model.learn(total_timesteps=steps_per_iter, callback=collector,
                        reset_num_timesteps=False, progress_bar=False)
            iteration += 1
            rows = collector.rows
            episodes_total += len(rows)
            recent = (recent + [[r[0], float(r[2])] for r in rows])[-max(smooth, len(rows)):]
            window = recent[-max(smooth, len(rows)):]
            dt = time.monotonic() - t0
            metrics: dict[str, Any] = {
                TIME_ATTR: iteration,
                METRIC: finite_mean([e[0] for e in window]),
                "episode_reward_mean_iter": finite_mean([r[0] for r in rows]),
                "episodes_smoothed": len(window),
                "episodes_this_iter": len(rows),
                "episodes_total": episodes_total,
                "success_rate": finite_mean([e[1] for e in window]),
                "success_rate_iter": (sum(r[2] for r in rows) / len(rows)) if rows else math.nan,
                "distance_mean": finite_mean([r[3] for r in rows]),
                "episode_len_mean": finite_mean([float(r[1]) for r in rows]),
                "timesteps": int(model.num_timesteps),
                "iteration_s": round(dt, 3),
                "steps_per_s": round(steps_per_iter / dt, 1) if dt > 0 else math.nan,
                "session": session,
                "restored_from": restored_from,
                "restored_iteration": restored_iteration,
                "restored_sha": restored_sha,
                "trial_index": index,
                **hp_report,
            }
            if iteration % period == 0 or iteration % every == 0 or iteration >= last:
                wall = wall_before + time.monotonic() - t_session
                ck_state = {"iteration": iteration, "episodes": episodes_total,
                            "trial_id": trial_id, "trial_index": index, "session": session,
                            "seed": run_config.train.seed, "resume": 0, "wall_time": wall,
                            "recent_episodes": recent[-smooth:], "hp": hp}
                with tempfile.TemporaryDirectory(prefix="piratenav-ckpt-") as tmp:
                    save_run_checkpoint(Path(tmp), model, run_config, ck_state)
                    tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(tmp))
            else:
                tune.report(metrics)
    finally:
        venv.close()

