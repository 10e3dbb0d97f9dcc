"""The decision at a mapped junction, in the learned top level's terms (§4.5): its outlet
slots and their features, from the robot's own map and clock only, and the choosers that
pick a slot (frontier, random, a trained policy).

Like the explorer, this module cannot read the network (a test checks its imports): every
feature comes from the :class:`~piratenav.missions.explore.FrontierExplorer`'s
:class:`~piratenav.missions.mapping.TopoMap`, its own record of which ports it left a node by,
and the view's clock.

Slots. The catalogue's junctions leave at most :data:`N_SLOTS` = 2 outlets (a tee entered by
one of its three ports; a corner leaves one), so the action is ``Discrete(2)``. The outlets of
:meth:`~piratenav.missions.explore.FrontierExplorer.options` are ordered canonically: straight
on first, then up, then down, then the horizontal ones in axis order. A decision with a single
outlet is taken without asking; a slot with no outlet (which the env never offers) picks slot 0.

Observation (``Box`` in [−1, 1]): per slot, :data:`SLOT_FEATURES`; then :data:`GLOBAL_FEATURES`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Generator

import numpy as np

from piratenav.missions.explore import ExploreOutcome, FrontierExplorer
from piratenav.missions.mapping import Dir, MapNode

__all__ = ["DIST_BOUND", "GLOBAL_FEATURES", "N_SLOTS", "SLOT_FEATURES", "Decision",
           "DecisionMemory", "SlotChooser", "SlotDecisions", "decision", "frontier_slot",
           "observation_size", "policy_slot_chooser", "random_slot_chooser", "run_with_slots",
           "slot_decisions", "slots"]

#: Outlet slots of one decision (the action's size).
N_SLOTS = 2
#: Distances on the map are divided by this and clipped to 1 (m).
DIST_BOUND = 10.0
#: Per slot, in order.
SLOT_FEATURES = (
    "valid",            # 1: the slot holds an outlet
    "unexplored",       # 1: the pipe through it is not on the map yet
    "frontier_dist",    # shortest way on the map through it to an unexplored outlet / DIST_BOUND
    "no_frontier",      # 1: no unexplored outlet can be reached that way
    "to_explored_node",  # 1: it leads to a mapped node with no unexplored port
    "edge_length",      # the mapped pipe's length / DIST_BOUND (0: unexplored)
    "straight_on",      # 1: it goes on along the arrival direction
    "vertical",         # its z component: 1 up, −1 down, 0 horizontal
    "times_taken",      # how often the robot left this node by it / 4 (clipped)
)
#: After the slots, in order.
GLOBAL_FEATURES = (
    "unexplored_ports",  # unexplored ports on the whole map / 10 (clipped)
    "nodes",            # mapped nodes / 30 (clipped)
    "time",             # sim time / the episode's time limit (clipped)
    "arrival_vertical",  # z component of the arrival direction
    "node_visits",      # decisions taken at this node before / 4 (clipped)
)


def observation_size() -> int:
    """Length of the observation vector."""
    return N_SLOTS * len(SLOT_FEATURES) + len(GLOBAL_FEATURES)


def _slot_key(d: Dir, straight: Dir) -> tuple[int, int, Dir]:
    return (0 if d == straight else 1, -d[2] if d[2] != 0 else 2, d)


def slots(explorer: FrontierExplorer, node: MapNode, entry: Dir) -> list[Dir]:
    """The outlets at ``node`` in slot order (see module doc)."""
    straight: Dir = (-entry[0], -entry[1], -entry[2])
    return sorted(explorer.options(node, entry), key=lambda d: _slot_key(d, straight))


@dataclass
class DecisionMemory:
    """What the robot remembers of its own decisions: how often it left each node by each
    port (explorer state, not the network's)."""

    taken: dict[tuple[int, Dir], int] = field(default_factory=dict)
    visits: dict[int, int] = field(default_factory=dict)

    def record(self, node: MapNode, out: Dir) -> None:
        self.taken[(node.id, out)] = self.taken.get((node.id, out), 0) + 1
        self.visits[node.id] = self.visits.get(node.id, 0) + 1


@dataclass
class Decision:
    """One decision: the node, the entry, the outlets in slot order and the observation."""

    node: MapNode
    entry: Dir
    outlets: list[Dir]
    observation: np.ndarray

    def outlet(self, slot: int) -> Dir:
        """The outlet of ``slot`` (slot 0 when ``slot`` holds none)."""
        return self.outlets[slot] if 0 <= slot < len(self.outlets) else self.outlets[0]


def decision(explorer: FrontierExplorer, node: MapNode, entry: Dir, memory: DecisionMemory,
             time: float, max_time: float) -> Decision:
    """The :class:`Decision` at ``node`` arrived through ``entry`` (see module doc)."""
    outlets = slots(explorer, node, entry)
    straight: Dir = (-entry[0], -entry[1], -entry[2])
    per = np.zeros((N_SLOTS, len(SLOT_FEATURES)))
    for k, d in enumerate(outlets[:N_SLOTS]):
        dist = explorer.frontier_distance(node, entry, d)
        nxt = explorer.map.edge_from(node, d)
        edge = node.ports.get(d)
        per[k] = [
            1.0,
            1.0 if node.ports.get(d) is None else 0.0,
            1.0 if dist is None else min(dist / DIST_BOUND, 1.0),
            1.0 if dist is None else 0.0,
            1.0 if nxt is not None and not nxt[0].unexplored() else 0.0,
            0.0 if edge is None else min(explorer.map.edges[edge].length / DIST_BOUND, 1.0),
            1.0 if d == straight else 0.0,
            float(d[2]),
            min(memory.taken.get((node.id, d), 0) / 4.0, 1.0),
        ]
    unexplored = sum(len(n.unexplored()) for n in explorer.map.nodes)
    glob = np.array([min(unexplored / 10.0, 1.0), min(len(explorer.map.nodes) / 30.0, 1.0),
                     min(time / max_time, 1.0) if max_time > 0 else 0.0, float(straight[2]),
                     min(memory.visits.get(node.id, 0) / 4.0, 1.0)])
    obs = np.clip(np.concatenate([per.ravel(), glob]), -1.0, 1.0).astype(np.float32)
    return Decision(node, entry, outlets, obs)


#: Picks a slot for a :class:`Decision`.
SlotChooser = Callable[[Decision], int]


def frontier_slot(explorer: FrontierExplorer) -> SlotChooser:
    """The frontier explorer's choice as a slot."""
    def pick(d: Decision) -> int:
        out = explorer.choose(d.node, d.entry)
        return d.outlets.index(out) if out in d.outlets else 0
    return pick


def random_slot_chooser(seed: int) -> SlotChooser:
    """A uniformly random slot among the decision's outlets (chance), seeded."""
    rng = np.random.default_rng(seed)
    return lambda d: int(rng.integers(min(len(d.outlets), N_SLOTS)))


def policy_slot_chooser(path: str | Path, deterministic: bool = True) -> SlotChooser:
    """The trained policy at ``path`` (an SB3 PPO zip): its most likely slot by default."""
    from stable_baselines3 import PPO

    model: Any = PPO.load(str(path), device="cpu")

    def pick(d: Decision) -> int:
        action, _ = model.predict(d.observation, deterministic=deterministic)
        return int(action)
    return pick


#: :func:`slot_decisions`: yields a :class:`Decision`, is sent a slot, returns the outcome.
SlotDecisions = Generator[Decision, int, ExploreOutcome]


def slot_decisions(explorer: FrontierExplorer, memory: DecisionMemory, max_time: float
                   ) -> SlotDecisions:
    """:meth:`~piratenav.missions.explore.FrontierExplorer.decisions` in slot terms: yields a
    :class:`Decision` where the robot has two outlets to pick from and is sent the slot; where
    it has one, that one is taken without asking; where the frontier finds nothing reachable
    left to explore on the map, the run stops as the frontier explorer's does."""
    steps = explorer.decisions()
    try:
        node, entry = next(steps)
        while True:
            out: Dir | None = None
            if explorer.choose(node, entry) is not None:
                outlets = slots(explorer, node, entry)
                if len(outlets) == 1:
                    out = outlets[0]
                else:
                    d = decision(explorer, node, entry, memory, explorer.view.time, max_time)
                    out = d.outlet(int((yield d)))
                memory.record(node, out)
            node, entry = steps.send(out)
    except StopIteration as done:
        return done.value  # type: ignore[no-any-return]


def run_with_slots(explorer: FrontierExplorer, chooser: SlotChooser, max_time: float
                   ) -> ExploreOutcome:
    """Explore with ``chooser`` picking the slot at every decision of :func:`slot_decisions`."""
    steps = slot_decisions(explorer, DecisionMemory(), max_time)
    try:
        d = next(steps)
        while True:
            d = steps.send(chooser(d))
    except StopIteration as done:
        return done.value  # type: ignore[no-any-return]
