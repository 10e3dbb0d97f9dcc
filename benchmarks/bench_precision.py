"""Does a bfloat16 PPO update learn what the float32 one does? One rollout, two updates (prints JSON).

    .venv/bin/python benchmarks/bench_precision.py [--agent enter-turn] [--model new-cnn]
        [--seed 0] [--set KEY=VALUE ...]

One rollout of the agent's default config (``ppo.n_steps`` × ``train.n_envs`` steps, the policy's
initial weights) is collected once. Then the same PPO update (same weights, same minibatch
order) runs twice: with ``policy.cnn_precision=float32`` and with ``bfloat16``. Reported:

* ``update_s`` of each — the speed-up bfloat16 buys;
* ``grad_cosine``: the cosine between the two updates' gradients on the first minibatch;
* ``kl_update``: the mean KL divergence, over the rollout's observations, from the policy before
  the update to the float32-updated one (how far one update moves it), and ``kl_between``: from
  the float32-updated to the bfloat16-updated one. ``kl_between`` far below ``kl_update`` means
  the bfloat16 update takes the float32 one's step, not a different one;
* ``value_rmse``: the root-mean-square gap between the two updated value functions.

A training run with each precision is the stronger test; this one is cheap enough to repeat.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from typing import Any

import piratenav.rl.train  # noqa: F401  (first: it sets OMP_WAIT_POLICY before torch loads)


def _update(model: Any, buffer: Any, seed: int, threads: int) -> tuple[float, list[Any]]:
    """One PPO update of ``model`` on a copy of ``buffer`` (minibatch order from ``seed``);
    its wall time and the gradients of its first minibatch."""
    import numpy as np
    import torch

    model.rollout_buffer = copy.deepcopy(buffer)
    grads: list[Any] = []

    def keep_first(_opt: Any, _args: Any, _kwargs: Any) -> None:
        if not grads:
            grads.extend(p.grad.detach().clone().flatten() for p in model.policy.parameters()
                         if p.grad is not None)

    hook = model.policy.optimizer.register_step_pre_hook(keep_first)
    np.random.seed(seed)
    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    t0 = time.perf_counter()
    model.train()
    elapsed = time.perf_counter() - t0
    hook.remove()
    return elapsed, grads


def compare(agent: str, model_name: str | None, seed: int, overrides: dict[str, Any]
            ) -> dict[str, Any]:
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import configure

    from piratenav.rl.config import make_config
    from piratenav.rl.envs import make_train_vec_env
    from piratenav.rl.train import new_model, update_threads

    over = {"train.seed": seed, **overrides, **({"policy.model": model_name} if model_name else {})}
    exact_cfg = make_config(agent, {**over, "policy.cnn_precision": "float32"})
    fast_cfg = make_config(agent, {**over, "policy.cnn_precision": "bfloat16"})
    venv = make_train_vec_env(exact_cfg.env_id, exact_cfg.env, exact_cfg.train.n_envs, seed, 0)
    try:
        exact, fast = new_model(exact_cfg, venv), new_model(fast_cfg, venv)
        fast.policy.load_state_dict(exact.policy.state_dict())
        before = copy.deepcopy(exact.policy)

        class Nothing(BaseCallback):
            def _on_step(self) -> bool:
                return True

        callback = Nothing()
        exact._setup_learn(exact_cfg.ppo.n_steps * exact_cfg.train.n_envs, callback)
        callback.init_callback(exact)
        torch.set_num_threads(1)
        exact.collect_rollouts(exact.env, callback, exact.rollout_buffer, exact_cfg.ppo.n_steps)
    finally:
        venv.close()
    buffer = exact.rollout_buffer
    threads = update_threads(exact_cfg)
    for m in (exact, fast):
        m.set_logger(configure(None, []))
        m._current_progress_remaining = 1.0
    t_exact, g_exact = _update(exact, buffer, seed, threads)
    t_fast, g_fast = _update(fast, buffer, seed, threads)
    ge, gf = torch.cat(g_exact), torch.cat(g_fast)
    obs = {k: torch.as_tensor(v.reshape(-1, *v.shape[2:])) for k, v in buffer.observations.items()}
    with torch.no_grad():
        d0 = before.get_distribution(obs).distribution
        de = exact.policy.get_distribution(obs).distribution
        df = fast.policy.get_distribution(obs).distribution
        kl_update = torch.distributions.kl_divergence(d0, de).sum(-1).mean().item()
        kl_between = torch.distributions.kl_divergence(de, df).sum(-1).mean().item()
        value_rmse = (exact.policy.predict_values(obs) - fast.policy.predict_values(obs)
                      ).pow(2).mean().sqrt().item()
    return {"agent": agent, "model": exact_cfg.policy.model, "steps": buffer.buffer_size * buffer.n_envs,
            "n_epochs": exact_cfg.ppo.n_epochs, "batch_size": exact_cfg.ppo.batch_size,
            "update_threads": threads,
            "update_s": {"float32": round(t_exact, 2), "bfloat16": round(t_fast, 2)},
            "speedup": round(t_exact / t_fast, 2),
            "grad_cosine": round(float(torch.nn.functional.cosine_similarity(ge, gf, dim=0)), 5),
            "kl_update": kl_update, "kl_between": kl_between,
            "value_rmse": round(value_rmse, 5)}


def main() -> None:
    from piratenav.rl.config import AGENTS, parse_assignment

    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agent", default="enter-turn", choices=AGENTS)
    parser.add_argument("--model", choices=("old-cnn", "new-cnn"),
                        help="policy model (default: the agent's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="config override (as piratenav train --set)")
    args = parser.parse_args()
    overrides = dict(parse_assignment(s) for s in args.set)
    print(json.dumps(compare(args.agent, args.model, args.seed, overrides)))


if __name__ == "__main__":
    main()
