"""``piratenav/Explore-v0``: the learned exploration top level's environment (§4.5).

One step is one decision at a mapped junction: the frontier explorer's own loop
(:meth:`~piratenav.missions.explore.FrontierExplorer.decisions`, through
:func:`~piratenav.missions.choice.slot_decisions`) drives the legs, detects and maps the
junctions and recovers when stuck; where it reaches a junction with two outlets to pick from,
the env hands the decision to the agent. A junction with one outlet is taken without asking.

Action: ``Discrete(2)``, the outlet slot (:mod:`piratenav.missions.choice`: straight on first,
then up, down, horizontal). Every step the env offers has two outlets, so no action is invalid
(a slot with no outlet would pick slot 0).

Observation: :func:`~piratenav.missions.choice.decision`'s vector, ``Box`` in [−1, 1], built
from the robot's map, its record of its own decisions and its clock only — never the network.

Reward (§4.5): the rise in explored percentage (the share of the network's elements the front
tip entered, §5.1.4, from the simulator's ground truth: the reward may read it, the observation
does not) times ``explore_weight`` / 100, minus ``time_cost`` per simulated second. The episode
ends when the map is complete (``explored``), nothing reachable is left, the robot is stuck (a
leg failed after its recoveries) — terminated — or at ``max_sim_time`` (``timeout``) —
truncated.

Scenario: a fresh closed network each reset (``closed=True``, ``p_transversal`` 0.75; one loop
for an even network seed, two for an odd one, as ``benchmarks/explore_table.py`` alternates
them), its seed drawn from ``[first_seed, first_seed + seeds)`` (training: from 100000, never the
evaluation networks 1000–1029) or given as ``reset(options={"network_seed": s})``; the start
roll is drawn from the same seed. A network where the robot stops before its first decision is
skipped for the next seed (``info["skipped"]``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from piratenav import EXPLORE_ENV
from piratenav.errors import InputError
from piratenav.missions.choice import (
    N_SLOTS,
    Decision,
    DecisionMemory,
    SlotDecisions,
    observation_size,
    slot_decisions,
)

__all__ = ["ENV_ID", "EXPLORE_AGENT", "ExploreConfig", "ExploreEnv", "explore_network",
           "require_explore_policy"]

ENV_ID = EXPLORE_ENV[0]
#: The folder of ``piratenav.policies`` the trained policy ships in.
EXPLORE_AGENT = "explore"


def require_explore_policy() -> Path:
    """The shipped exploration policy's path; an :class:`InputError` on ``--top`` when none
    ships."""
    from piratenav import policies

    path = policies.policy_dir(EXPLORE_AGENT) / "model.zip"
    if not path.is_file():
        raise InputError("--top", f"learned: no trained exploration policy ships ({ENV_ID}, "
                                  f"src/piratenav/policies/{EXPLORE_AGENT}/model.zip); use "
                                  f"--top frontier")
    return path


@dataclass(frozen=True)
class ExploreConfig:
    """Scenario and reward of :class:`ExploreEnv` (see the module doc)."""

    max_sim_time: float = 400.0
    explore_weight: float = 1.0
    time_cost: float = 0.001
    p_transversal: float = 0.75
    first_seed: int = 100_000
    seeds: int = 1_000_000
    drift: float = 0.0
    #: Networks tried per reset before giving up (one where the robot stops before deciding
    #: anything is skipped).
    max_skips: int = 5

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> None:
        """An :class:`InputError` naming an unknown option."""
        names = sorted(f.name for f in fields(cls))
        for key in options:
            if key not in names:
                raise InputError(key, f"unknown option for {cls.__name__}; allowed: "
                                      f"{', '.join(names)}")

    def __post_init__(self) -> None:
        for name in ("max_sim_time", "explore_weight"):
            if not getattr(self, name) > 0:
                raise InputError(name, f"must be positive, got {getattr(self, name)!r}")
        for name in ("time_cost", "drift"):
            if getattr(self, name) < 0:
                raise InputError(name, f"must be >= 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.p_transversal <= 1.0:
            raise InputError("p_transversal", f"must be in [0, 1], got {self.p_transversal!r}")
        for name in ("seeds", "max_skips"):
            if getattr(self, name) < 1:
                raise InputError(name, f"must be a positive integer, got {getattr(self, name)!r}")


def explore_network(seed: int, p_transversal: float = 0.75) -> Any:
    """The closed network of ``seed``: ``benchmarks/explore_table.py``'s (one loop for an even
    seed, two for an odd one; ``p_transversal`` 0.75, §5.3.4)."""
    from piratenav.pipes.config import NetworkConfig
    from piratenav.pipes.generate import generate

    return generate(NetworkConfig.from_options(closed=True, loops=1 + seed % 2,
                                               p_transversal=p_transversal),
                    np.random.default_rng(seed))


class ExploreEnv(gym.Env[np.ndarray, np.int64]):
    """The exploration top level's environment (see the module doc)."""

    metadata = {"render_modes": []}

    def __init__(self, config: ExploreConfig | None = None, **overrides: Any) -> None:
        ExploreConfig.check_options(overrides)
        self.config = replace(config or ExploreConfig(), **overrides)
        self.action_space = spaces.Discrete(N_SLOTS)
        self.observation_space = spaces.Box(-1.0, 1.0, (observation_size(),), dtype=np.float32)
        self.sim: Any = None
        self.explorer: Any = None
        self._steps: SlotDecisions | None = None
        self._decision: Decision | None = None
        self.network_seed = -1

    # ---- ground truth (reward and info only) -----------------------------------------------
    def _explored(self) -> float:
        return 100.0 * len(set(self.sim.visited)) / len(self.sim.network.elements)

    def _start(self, seed: int) -> Decision | None:
        from piratenav.missions.explore import FrontierExplorer
        from piratenav.missions.robot_view import Simulation

        c = self.config
        self.network_seed = seed
        self.sim = Simulation(explore_network(seed, c.p_transversal), seed=seed,
                              max_sim_time=c.max_sim_time, drift=c.drift)
        self.explorer = FrontierExplorer(self.sim.view())
        self._steps = slot_decisions(self.explorer, DecisionMemory(), c.max_sim_time)
        try:
            return next(self._steps)
        except StopIteration:
            return None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """A fresh network (see the module doc) driven to its first decision."""
        super().reset(seed=seed)
        c = self.config
        opts = options or {}
        net_seed = opts.get("network_seed")
        if net_seed is None:
            net_seed = c.first_seed + int(self.np_random.integers(c.seeds))
        skipped: list[int] = []
        for _ in range(c.max_skips):
            d = self._start(int(net_seed))
            if d is not None:
                break
            skipped.append(int(net_seed))
            net_seed = c.first_seed + int(self.np_random.integers(c.seeds))
        else:
            raise RuntimeError(f"no decision on networks {skipped}: the robot stopped first")
        self._decision = d
        self._last = (self._explored(), self.sim.ctl.time)
        return d.observation, {"network_seed": self.network_seed, "skipped": skipped,
                               "explored_percent": self._last[0], "sim_time": self._last[1]}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        assert self._steps is not None and self._decision is not None, "call reset() first"
        c = self.config
        slot = int(np.asarray(action).reshape(-1)[0])
        info: dict[str, Any] = {"network_seed": self.network_seed, "slot": slot,
                                "outlet": list(self._decision.outlet(slot))}
        terminated = truncated = False
        try:
            self._decision = self._steps.send(slot)
            obs = self._decision.observation
        except StopIteration as done:
            outcome = done.value
            info.update(reason=outcome.reason, recoveries=outcome.recoveries,
                        map_complete=self.explorer.map.complete)
            truncated = outcome.reason == "timeout"
            terminated = not truncated
            obs = np.zeros(self.observation_space.shape, np.float32)
            self._steps = None
        explored, t = self._explored(), self.sim.ctl.time
        reward = c.explore_weight * (explored - self._last[0]) / 100.0 \
            - c.time_cost * (t - self._last[1])
        self._last = (explored, t)
        info.update(explored_percent=explored, sim_time=t)
        if self._steps is None:
            self._decision = None
        return obs, float(reward), terminated, truncated, info
