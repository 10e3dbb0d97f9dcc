"""DAgger inside the hierarchy: label the states a learned turn half meets where the top level
hands it over (Ross, Gordon & Bagnell 2011; §4.4).

BackTurn-v0 starts the robot bent along the turn, or after the per-step enter-turn expert's
success (``start="entered"``); EnterTurn-v0 clamped in its lead-in, rolled for the turn.
Inside a traverse each half starts wherever the options before it left the robot (in a wide
corner after a learned enter half: both V's clamped, the back apex at its limit, the wheels
still turning), states the tasks never drew. :func:`record_hierarchy_demos` runs the rules top
level over generated networks (§5.3.4's scenario) with every shipped sub-policy and
``learner`` as the ``agent``'s half (``back-turn`` or ``enter-turn``), no scripted fallback,
and labels every step of every such half with the task's per-step expert
(:class:`~piratenav.envs.expert.BackTurnExpert` or
:class:`~piratenav.envs.expert.EnterTurnExpert`, on the hierarchy's route), the learner
acting. Each half is one episode of the folder, aggregated after the episodes of
``aggregate`` (a demonstration or DAgger folder of the agent, whose env options the recording
takes over so the observations match), ready for ``piratenav train AGENT --demos OUT
--timesteps 0``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from piratenav.errors import InputError
from piratenav.hierarchy.options import OptionContext, OptionObserver, Outcome, SubPolicy
from piratenav.io import atomic_write_bytes, atomic_write_text
from piratenav.rl.demos import (
    MANIFEST,
    Recording,
    _copy_episodes,
    _npz,
    _read_manifest,
    dagger_manifest,
)

__all__ = ["AGENTS", "BackHalfLabeller", "HalfLabeller", "TRAVERSE_SCENARIO",
           "record_hierarchy_demos"]

#: The agents whose halves can be labelled.
AGENTS = ("back-turn", "enter-turn")

#: §5.3.4's networks: 5 segments, half the bends tees, every tee transversal.
TRAVERSE_SCENARIO: dict[str, Any] = {"segments": 5, "p_tee": 0.5, "p_transversal": 1.0}


class HalfLabeller(OptionObserver):
    """Records every learned ``agent`` half of a run: the learner's observations and actions,
    the expert's label of each state, the task's rewards, and the half's outcome."""

    def __init__(self, agent: str = "back-turn") -> None:
        if agent not in AGENTS:
            raise InputError("--agent", f"one of {', '.join(AGENTS)}, not {agent!r}")
        self.agent = agent
        self.episodes: list[Recording] = []
        self._rec: Recording | None = None
        self._expert: Any = None

    def begin(self, ctx: OptionContext, sub: SubPolicy, goal: Any) -> None:
        from piratenav.envs.expert import BackTurnExpert, EnterTurnExpert, task_view

        if sub.agent != self.agent:
            return
        expert = BackTurnExpert if self.agent == "back-turn" else EnterTurnExpert
        self._expert = expert(task_view(sub.task, goal, ctx.ctl.route))
        self._expert.reset()
        self._rec = Recording()

    def step(self, sub: SubPolicy, obs: dict[str, np.ndarray], action: np.ndarray) -> None:
        if self._rec is None:
            return
        self._rec.obs.append({k: np.array(v) for k, v in obs.items()})
        self._rec.actions.append(np.asarray(self._expert.action(), dtype=np.float32))
        self._rec.executed.append(np.asarray(action, dtype=np.float32))

    def evaluated(self, sub: SubPolicy, ev: Any) -> None:
        if self._rec is not None:
            self._rec.rewards.append(float(ev.reward))

    def end(self, sub: SubPolicy, outcome: Outcome) -> None:
        if self._rec is None:
            return
        self._rec.success, self._rec.ended_by = bool(outcome.ok), outcome.reason
        if self._rec.actions:
            self.episodes.append(self._rec)
        self._rec = None


class BackHalfLabeller(HalfLabeller):
    """:class:`HalfLabeller` of the back-turn half."""

    def __init__(self) -> None:
        super().__init__("back-turn")


def record_hierarchy_demos(learner: str | Path, aggregate: str | Path, out: str | Path,
                           networks: int, first_seed: int,
                           log: Callable[[str], None] | None = None,
                           agent: str = "back-turn") -> dict[str, Any]:
    """Run the rules top level over ``networks`` generated networks (seeds ``first_seed`` …,
    :data:`TRAVERSE_SCENARIO`) with ``learner`` as the ``agent``'s half (module doc); write
    the episodes of ``aggregate`` and then every labelled half into ``out``; the manifest."""
    from piratenav import policies as shipped
    from piratenav.apps.network import make_network
    from piratenav.hierarchy import build_registry, run_hierarchy
    from piratenav.rl.config import make_config

    if agent not in AGENTS:
        raise InputError("--agent", f"one of {', '.join(AGENTS)}, not {agent!r}")
    if networks < 1:
        raise InputError("--networks", f"must be at least 1, got {networks}")
    out = Path(out)
    if (out / MANIFEST).exists():
        raise InputError("--out", f"{out} already holds demonstrations; choose another --out")
    if not Path(learner).is_file():
        raise InputError("--policy", f"{learner} is not a model file")
    earlier_manifest = _read_manifest(aggregate, agent, "--aggregate")
    config = make_config(agent, {f"env.{k}": v for k, v in earlier_manifest["env"].items()})
    out.mkdir(parents=True, exist_ok=True)
    earlier, rows = _copy_episodes(aggregate, agent, config, out)
    agents = [a for a in shipped.available()
              if a in ("clamp-drive", "enter-turn", "back-turn", "rotate")]
    paths: dict[str, Path | None] = {a: shipped.shipped_policy(a) for a in agents}
    paths[agent] = Path(learner)
    registry = build_registry(policies=paths)
    new: list[dict[str, Any]] = []
    routes = []
    t0 = time.perf_counter()
    for seed in range(first_seed, first_seed + networks):
        labeller = HalfLabeller(agent)
        net = make_network(seed, TRAVERSE_SCENARIO)
        result = run_hierarchy(net, seed=seed, registry=registry, fallback=False,
                               observer=labeller)
        routes.append(result.success)
        for rec in labeller.episodes:
            actions, executed = np.stack(rec.actions), np.stack(rec.executed)
            name = f"episode-{len(rows) + len(new):04d}.npz"
            atomic_write_bytes(out / name, _npz(rec))
            new.append({"file": name, "seed": seed, "steps": len(actions),
                        "return": round(float(sum(rec.rewards)), 3), "replay_success": True,
                        "learner_success": rec.success, "ended_by": rec.ended_by,
                        "label_error": round(float(np.mean(np.abs(executed - actions))), 4)})
        if log is not None:
            halves = labeller.episodes
            log(f"network {seed}: {result.reason}; {len(halves)} {agent} halves, "
                f"{sum(r.success for r in halves)} succeeded")
    rnd = {"policy": str(learner), "beta": 0.0, "seed": first_seed, "episodes": len(new),
           "networks": networks, "routes_reached": int(sum(routes)),
           "decisions": int(sum(r["steps"] for r in new)),
           "learner_success_rate": round(float(np.mean([r["learner_success"] for r in new])), 4)
           if new else 0.0, "in_hierarchy": True,
           "wall_time": round(time.perf_counter() - t0, 1)}
    manifest = dagger_manifest(config, earlier, rows, new, rnd)
    atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    return manifest
