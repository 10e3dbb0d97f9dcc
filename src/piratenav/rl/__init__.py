"""Reinforcement learning: a thin layer over Stable-Baselines3 (§4.3.5, §5.4, §6.1).

* :mod:`piratenav.rl.config`   — typed, frozen run configs per agent (Table 6.1), dotted keys
* :mod:`piratenav.rl.policies` — the old / new CNN feature extractors and the LSTM variant
* :mod:`piratenav.rl.envs`     — vectorised training envs, disjoint train / eval seed spaces
* :mod:`piratenav.rl.train`    — PPO / RecurrentPPO training with atomic checkpoints, resume
* :mod:`piratenav.rl.evaluate` — fresh-seed evaluation of a saved policy
* :mod:`piratenav.rl.metrics`  — the §6.1 metrics from the episode log
* :mod:`piratenav.rl.plot`     — figs. 6.4 / 6.6 / 6.9-style PNGs of a run
"""

from piratenav.rl.config import AGENTS, RunConfig, make_config

__all__ = ["AGENTS", "RunConfig", "make_config"]
