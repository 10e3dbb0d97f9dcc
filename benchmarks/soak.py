"""Soak: many short random-control episodes over fresh networks, counting what must never happen.

Episode ``k`` of soak seed ``S`` has its own seed (``S·2³² + k``) and one of five kinds, in turn:
the four task envs of the task table with domain randomisation on (each reset draws a fresh
scenario network from the seed; the actions are uniform random), and a whole generated network
(§5.1) driven by the scripted controller for a short while. Counted per kind:

* ``exceptions``: anything raised (the message and the seed are kept);
* ``non_finite``: a non-finite qpos/qvel, observation entry or reward;
* ``mujoco_warnings``: episodes with any of MuJoCo's warnings (``data.warning[i].number``);
* ``escapes``: a robot geom farther from the network's centreline than the pipe's radius plus a
  margin, not beyond an open port (through a wall); leaving through an open port is counted as
  ``left_open_port``, an outcome, not a failure.

Prints one JSON object: the episodes, the distinct networks, the counts per kind, and each
failure with its episode index and seed; ``--replay K`` runs episode ``K`` again alone.

    python benchmarks/soak.py --episodes 200 --workers 2 --json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
import traceback
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from piratenav.tasks import TASKS  # noqa: E402

KINDS: tuple[str, ...] = tuple(f"env:{t.agent}" for t in TASKS) + ("scripted",)
#: Simulated seconds of a random env episode and of a scripted run.
ENV_SECONDS = 0.75
SCRIPTED_SECONDS = 1.5
#: Metres beyond the pipe's inner radius a robot geom's centre may lie before it has escaped.
MARGIN = 0.01
#: Scripted runs: check every this many control steps (0.01 s each).
SCRIPTED_CHECK_EVERY = 5

_ENVS: dict[str, Any] = {}


def episode_seed(seed: int, k: int) -> int:
    return (seed << 32) | k


def _network_id(network: Any) -> str:
    return hashlib.sha1(network.to_json(indent=None).encode()).hexdigest()[:16]


class _Checks:
    """What one episode saw."""

    def __init__(self) -> None:
        self.non_finite: list[str] = []
        self.escapes: list[str] = []
        self.left_open_port = False
        self.warnings: Counter[str] = Counter()

    def world(self, world: Any) -> None:
        from piratenav.sim.world import health_check

        for problem in health_check(world, tolerance=MARGIN):
            if problem.startswith("warning "):
                continue  # counted from data.warning at the end
            if problem.startswith("non-finite"):
                self._add(self.non_finite, problem)
            elif "out of open port" in problem:
                self.left_open_port = True
            else:
                self._add(self.escapes, problem)

    def values(self, what: str, value: Any) -> None:
        if isinstance(value, dict):
            for key, v in value.items():
                self.values(f"{what}.{key}", v)
            return
        arr = np.asarray(value)
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            self._add(self.non_finite, f"non-finite {what}")

    def end(self, world: Any) -> None:
        self.warnings.update(world.warnings())

    @staticmethod
    def _add(into: list[str], text: str) -> None:
        if len(into) < 3 and text not in into:
            into.append(text)


def _env_episode(kind: str, seed: int, checks: _Checks) -> tuple[str, int]:
    """A random-action episode of the task env ``kind``; (network id, control steps)."""
    import gymnasium as gym

    from piratenav.tasks import task

    spec = task(kind.split(":", 1)[1])
    env = _ENVS.get(kind)
    if env is None:
        env = _ENVS[kind] = gym.make(spec.env_id, randomize=True,
                                     max_episode_seconds=ENV_SECONDS)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    world = env.unwrapped.world
    checks.values("obs", obs)
    steps = 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        world = env.unwrapped.world  # a windowed world may rebuild
        checks.values("obs", obs)
        checks.values("reward", float(reward))
        checks.world(world)
        if terminated or truncated:
            break
    checks.end(world)
    return _network_id(env.unwrapped.network), steps


def _scripted_episode(seed: int, checks: _Checks) -> tuple[str, int]:
    """A freshly generated network (1–5 segments, every bend kind) under the scripted
    controller for :data:`SCRIPTED_SECONDS`; (network id, control steps)."""
    from piratenav.apps.network import make_network
    from piratenav.control import run_scripted

    rng = np.random.default_rng(seed)
    net = make_network(int(rng.integers(2**31)), {"segments": int(rng.integers(1, 6))})
    seen: list[Any] = []

    def check(world: Any) -> None:
        if not seen:
            seen.append(world)
        checks.world(world)

    result = run_scripted(net, seed=int(rng.integers(2**31)), max_sim_time=SCRIPTED_SECONDS,
                          on_frame=check, frame_every=SCRIPTED_CHECK_EVERY)
    if seen:
        checks.end(seen[0])
    if result.reason == "unstable":
        checks._add(checks.non_finite, "scripted run ended unstable")
    return _network_id(net), int(round(result.sim_time / 0.01))


def run_episode(seed: int, k: int) -> dict[str, Any]:
    """Soak episode ``k`` of soak seed ``seed``: its record (kind, seed, network, what it saw)."""
    kind = KINDS[k % len(KINDS)]
    s = episode_seed(seed, k)
    checks = _Checks()
    record: dict[str, Any] = {"episode": k, "kind": kind, "seed": s, "network": None,
                              "steps": 0, "exception": None}
    t0 = time.perf_counter()
    try:
        if kind == "scripted":
            record["network"], record["steps"] = _scripted_episode(s, checks)
        else:
            record["network"], record["steps"] = _env_episode(kind, s, checks)
    except Exception as err:  # noqa: BLE001 - counting them is the point
        tb = traceback.extract_tb(err.__traceback__)[-1]
        record["exception"] = f"{type(err).__name__}: {err} ({Path(tb.filename).name}:{tb.lineno})"
        _ENVS.pop(kind, None)  # an env that raised is not trusted again
    record.update(non_finite=checks.non_finite, escapes=checks.escapes,
                  left_open_port=checks.left_open_port, warnings=dict(checks.warnings),
                  wall=time.perf_counter() - t0)
    return record


def run_piece(seed: int, start: int, count: int) -> list[dict[str, Any]]:
    """Episodes ``start`` .. ``start + count − 1`` (one worker's share)."""
    import torch

    torch.set_num_threads(1)
    return [run_episode(seed, k) for k in range(start, start + count)]


def summarise(records: list[dict[str, Any]], seed: int, workers: Any, wall: float
              ) -> dict[str, Any]:
    """The soak's one JSON object."""
    per_kind: dict[str, dict[str, Any]] = {}
    failures = []
    for r in records:
        c = per_kind.setdefault(r["kind"], {"episodes": 0, "exceptions": 0, "non_finite": 0,
                                            "mujoco_warnings": 0, "escapes": 0,
                                            "left_open_port": 0, "steps": 0, "wall_s": 0.0})
        c["episodes"] += 1
        c["steps"] += r["steps"]
        c["wall_s"] = round(c["wall_s"] + r["wall"], 2)
        c["left_open_port"] += bool(r["left_open_port"])
        kinds = {"exceptions": r["exception"] is not None, "non_finite": bool(r["non_finite"]),
                 "mujoco_warnings": bool(r["warnings"]), "escapes": bool(r["escapes"])}
        for key, bad in kinds.items():
            c[key] += bad
        if any(kinds.values()):
            failures.append({"episode": r["episode"], "kind": r["kind"], "seed": r["seed"],
                             "what": [k for k, bad in kinds.items() if bad],
                             "exception": r["exception"], "non_finite": r["non_finite"],
                             "escapes": r["escapes"], "warnings": r["warnings"]})
    totals = {key: sum(c[key] for c in per_kind.values())
              for key in ("exceptions", "non_finite", "mujoco_warnings", "escapes")}
    return {"episodes": len(records),
            "networks": len({r["network"] for r in records if r["network"]}),
            "seed": seed, "workers": workers, "wall_s": round(wall, 1),
            "episodes_per_s": round(len(records) / wall, 3) if wall > 0 else None,
            "env_seconds": ENV_SECONDS, "scripted_seconds": SCRIPTED_SECONDS, "margin_m": MARGIN,
            "totals": totals, "per_kind": per_kind, "failures": failures,
            "replay": "python benchmarks/soak.py --seed SEED --replay EPISODE"}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=200, help="episodes (default 200)")
    p.add_argument("--workers", type=int, help="worker processes (default: every core)")
    p.add_argument("--address", help="run the pieces as Ray tasks on this cluster")
    p.add_argument("--seed", type=int, default=0, help="soak seed (default 0)")
    p.add_argument("--replay", type=int, metavar="EPISODE", help="run one episode again")
    p.add_argument("--json", action="store_true", help="only the JSON object")
    args = p.parse_args(argv)
    if args.episodes < 1 or args.seed < 0 or (args.workers is not None and args.workers < 1):
        p.error("--episodes and --workers must be at least 1, --seed at least 0")
    if args.replay is not None:
        record = run_episode(args.seed, args.replay)
        print(json.dumps(record))
        return 0
    from piratenav.rl.evaluate import chunks, default_workers, spread

    workers = min(args.workers or default_workers(args.episodes), args.episodes)
    log = None if args.json else (lambda rows: print(f"{len(rows)} more episodes done",
                                                     file=sys.stderr))
    t0 = time.perf_counter()
    pieces = [(args.seed, start, count) for start, count in chunks(args.episodes, workers)]
    records = spread(run_piece, pieces, workers, args.address, log)
    out = summarise(records, args.seed, workers if args.address is None else
                    f"ray:{args.address}", time.perf_counter() - t0)
    print(json.dumps(out))
    return 0 if not any(out["totals"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
