"""Behaviour cloning on the operator's demonstrations before PPO (``train.demos``).

On SB3's own policy: minibatches of (observation, operator action) maximise the action's
log-likelihood under the policy's distribution (``policy.evaluate_actions``: the tasks'
Gaussian, or one categorical per component of the top level's MultiDiscrete action, whose
demonstrated actions are the walker's option and subgoal indices), and the value head
regresses the demonstrations' discounted returns, for ``bc.epochs`` epochs with Adam at
``bc.learning_rate``. A Gaussian's log standard deviation is not trained (the likelihood would
shrink it and leave PPO nothing to explore with), so cloning fits the mean action.

With reward normalisation (``train.normalize_reward``) the value head learns normalised returns:
the run's running return statistics are first fed the demonstrations' rewards exactly as
VecNormalize would see them, then the rewards are normalised with them. Everything is drawn from
``train.seed``: the same demonstrations and seed give the same weights.

A run whose env hides the previous action (``env.observe_previous_action=false``) clones
demonstrations recorded with it seen: their ``previous_action`` entries are zeroed first, as the
env would give them (the previous action changes nothing but the observation).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piratenav.errors import InputError
from piratenav.rl.config import RunConfig


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = Σ_i γ^i r_{t+i} of one episode (ending in a terminal state)."""
    out = np.zeros(len(rewards), dtype=np.float64)
    g = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        g = float(rewards[t]) + gamma * g
        out[t] = g
    return out


def _normalised_rewards(episodes: list[dict[str, np.ndarray]], venv: Any, gamma: float
                        ) -> list[np.ndarray]:
    from stable_baselines3.common.vec_env import VecNormalize

    if not isinstance(venv, VecNormalize) or not venv.norm_reward:
        return [e["rewards"].astype(np.float64) for e in episodes]
    for e in episodes:  # as VecNormalize's running return, one episode at a time
        ret = 0.0
        for r in e["rewards"]:
            ret = ret * gamma + float(r)
            venv.ret_rms.update(np.array([ret]))
    scale = np.sqrt(venv.ret_rms.var + venv.epsilon)
    return [np.clip(e["rewards"] / scale, -venv.clip_reward, venv.clip_reward) for e in episodes]


#: Env options that give an action its meaning: demonstrations must share them with the run.
ACTION_OPTIONS = ("action_space", "forced_clamp", "clamp_joint", "control_dt")


def _same_actions(manifest: dict[str, Any], config: RunConfig) -> None:
    from piratenav.rl.config import env_config_dict

    mine = env_config_dict(config)
    theirs = manifest.get("env_config", {})
    for key in ACTION_OPTIONS:
        if key in mine and key in theirs and mine[key] != theirs[key]:
            raise InputError("--demos", f"the demonstrations were recorded with env.{key}="
                                        f"{theirs[key]}, this run has {mine[key]}")


def hide_previous_action(obs: dict[str, np.ndarray], config: RunConfig) -> None:
    """Zero the ``previous_action`` entries of demonstration states in place where ``config``'s
    env does not observe them."""
    if config.env.get("observe_previous_action", True) or "state" not in obs:
        return
    from piratenav.envs.base import field_slice, make_config
    from piratenav.tasks import agent_task

    row = agent_task(config.agent)
    task = row.load("task")(make_config(row.load("config"), **dict(config.env)))
    obs["state"] = obs["state"].copy()
    obs["state"][:, field_slice(task.state_fields(), "previous_action")] = 0.0


def pretrain(model: Any, venv: Any, config: RunConfig) -> dict[str, float]:
    """Clone ``config.train.demos`` into ``model.policy`` (see the module doc); returns the
    last epoch's mean negative log-likelihood and value loss."""
    import torch

    from piratenav.rl.demos import load_demos

    if config.policy.model == "lstm":
        raise InputError("--demos", "behaviour cloning takes the feed-forward models "
                                    "(policy.model=old-cnn or new-cnn), not lstm")
    manifest, episodes = load_demos(str(config.train.demos), config.agent)
    _same_actions(manifest, config)
    policy = model.policy
    keys = list(policy.observation_space.spaces)
    missing = [k for k in keys if f"obs_{k}" not in episodes[0]]
    act = episodes[0]["actions"].shape[1:]
    if missing or act != policy.action_space.shape:
        raise InputError("--demos", f"demonstrations of another observation or action space "
                                    f"(actions {act}, this run's {policy.action_space.shape})")
    obs = {k: np.concatenate([e[f"obs_{k}"] for e in episodes]) for k in keys}
    hide_previous_action(obs, config)
    actions = np.concatenate([e["actions"] for e in episodes]).astype(np.float32)
    rewards = _normalised_rewards(episodes, venv, config.ppo.gamma)
    returns = np.concatenate([discounted_returns(r, config.ppo.gamma) for r in rewards])
    try:  # SB3's own conversion (it transposes images to channels first)
        policy.obs_to_tensor({k: obs[k][:1] for k in keys})
    except ValueError:
        shapes = {k: obs[k].shape[1:] for k in keys}
        raise InputError("--demos", f"demonstrations of observation shapes {shapes}, not this "
                                    f"run's") from None
    bc = config.bc
    torch.manual_seed(config.train.seed)
    rng = np.random.default_rng(config.train.seed)
    params = [p for name, p in policy.named_parameters() if name != "log_std"]
    optimizer = torch.optim.Adam(params, lr=bc.learning_rate)
    device = policy.device
    n = len(actions)
    policy.set_training_mode(True)
    stats = {"nll": 0.0, "value_loss": 0.0}
    for _ in range(bc.epochs):
        order = rng.permutation(n)
        nll_sum = v_sum = 0.0
        for start in range(0, n, bc.batch_size):
            idx = order[start:start + bc.batch_size]
            batch, _ = policy.obs_to_tensor({k: obs[k][idx] for k in keys})
            a = torch.as_tensor(actions[idx], device=device)
            g = torch.as_tensor(returns[idx], dtype=torch.float32, device=device)
            values, log_prob, _ = policy.evaluate_actions(batch, a)
            nll = -log_prob.mean()
            value_loss = torch.nn.functional.mse_loss(values.flatten(), g)
            loss = nll + bc.value_coef * value_loss
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, config.ppo.max_grad_norm)
            optimizer.step()
            nll_sum += float(nll.detach()) * len(idx)
            v_sum += float(value_loss.detach()) * len(idx)
        stats = {"nll": nll_sum / n, "value_loss": v_sum / n}
    policy.set_training_mode(False)
    return stats
