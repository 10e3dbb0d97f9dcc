"""The top level (piratenav.hierarchy): option registry, subgoals, traversals of short presets
with the shipped clamp-drive policy, the fallback to the scripted drive, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from piratenav.control import ScriptedController
from piratenav.errors import InputError
from piratenav.hierarchy import (
    LearnedClampDrive,
    OptionContext,
    Registry,
    ScriptedDrive,
    ScriptedRotate,
    ScriptedTurn,
    Situation,
    build_registry,
    run_hierarchy,
    subgoal_of,
)
from piratenav.pipes.goals import DIRECTIONS, resolve_goal
from piratenav.pipes.presets import preset
from piratenav.pipes.route import plan_scripted_route, route_line
from piratenav.sim.world import build_world


@pytest.fixture(scope="module")
def registry() -> Registry:
    return build_registry()


def test_the_registry_picks_the_shipped_policy_for_clamp_drive_and_scripted_moves_elsewhere(
        registry: Registry) -> None:
    assert isinstance(registry["clamp_drive"], LearnedClampDrive)
    assert isinstance(registry["rotate"], ScriptedRotate)
    assert isinstance(registry["turn"], ScriptedTurn)
    assert registry.describe() == {"clamp_drive": "clamp_drive(learned)",
                                   "rotate": "rotate(scripted)", "turn": "turn(scripted)"}
    assert registry.why["clamp_drive"].startswith("learned: ")
    assert isinstance(registry.fallback("clamp_drive"), ScriptedDrive)
    # the learned option sees the observation its policy was trained on
    task = registry["clamp_drive"].task
    assert registry["clamp_drive"].model.observation_space["state"].shape == \
        task.observation_space["state"].shape
    assert task.action_space.shape == registry["clamp_drive"].model.action_space.shape


def test_without_shipped_policies_or_with_learning_off_everything_is_scripted() -> None:
    for reg in (build_registry(available=[]), build_registry(learned=False)):
        assert set(reg.describe().values()) == {"clamp_drive(scripted)", "rotate(scripted)",
                                                "turn(scripted)"}
    assert "no shipped policy for clamp-drive" in build_registry(available=[]).why["clamp_drive"]


def test_subgoals_name_the_route_outlet() -> None:
    for name, kind in (("corner", int), ("tee-horizontal", str), ("tee-longitudinal", str)):
        net = preset(name)
        order, _, _ = plan_scripted_route(net)
        bend = route_line(net, order).bends[0]
        goal = subgoal_of(net, bend)
        assert isinstance(goal, kind)
        assert goal in DIRECTIONS or goal in ("left", "right")
        assert resolve_goal(net, bend.element, goal) == (bend.element, bend.exit)


def test_a_turn_given_a_subgoal_for_another_outlet_refuses() -> None:
    net = preset("tee-horizontal")
    order, _, _ = plan_scripted_route(net)
    route = route_line(net, order)
    bend = route.bends[0]
    other = "right" if subgoal_of(net, bend) == "left" else "left"
    ctx = OptionContext(ScriptedController(build_world(net), route), np.random.default_rng(0))
    with pytest.raises(InputError, match="subgoal"):
        ScriptedTurn().run(ctx, Situation("turn", route.line.length, 0.0, bend, other))


def test_the_straight_is_driven_by_the_learned_policy_to_the_end(registry: Registry) -> None:
    result = run_hierarchy(preset("straight"), seed=0, registry=registry)
    assert result.success and result.reason == "reached target"
    # the learned drive stops end_slack short of the open end; the scripted drive creeps on
    assert result.sequence() == ["clamp_drive(learned)", "clamp_drive(scripted)"]
    learned = result.log[0]
    assert learned.ok and learned.steps > 0 and learned.distance > 0.5
    assert result.log[1].option == "take_over(scripted)"
    assert result.fallbacks == 0
    # the policy stops clamped short of the open end; the finish drives the last centimetres
    assert result.learned_distance > 0.7 * result.distance
    d = result.to_dict()
    assert {"options", "fallbacks", "learned_distance", "registry", "log"} <= set(d)
    assert d["options"]["clamp_drive(learned)"]["count"] == 1
    assert sum(o["sim_time"] for o in d["options"].values()) <= result.sim_time


def test_a_corner_is_a_learned_drive_maybe_a_roll_the_turn_and_a_learned_drive(
        registry: Registry) -> None:
    # eight straights after the corner: room for the learned drive once the robot is clear.
    # Horizontal corners: climbing straight up out of a corner the learned drive is marginal.
    # Even level, the learned drive after a turn falls in a few runs in ten, and which ones
    # differs between CPUs' floating point; this test is about the order of options, not that
    # policy's success rate (its card), so every run must have the order and one of three the
    # whole way
    result = None
    for rotation in (1, 0, 3):
        run = run_hierarchy(preset("corner", lead_out=8, rotation=rotation), seed=0,
                            registry=registry)
        order = run.sequence()
        assert order[0] == "clamp_drive(learned)" and order.count("turn(scripted)") == 1
        turn = order.index("turn(scripted)")
        moves = [r for r in run.log if not r.option.startswith("take_over")]
        assert order[turn + 1] == "clamp_drive(learned)" and moves[turn].ok
        if run.success:
            result = run
            break
        assert run.reason == "fell" and run.sequence()[-1] == "clamp_drive(learned)"
    assert result is not None and result.fallbacks == 0
    seq = result.sequence()
    assert seq[0] == "clamp_drive(learned)" and seq.count("turn(scripted)") == 1
    k = seq.index("turn(scripted)")
    # a roll, when the start roll is not already right, comes just before the turn
    assert seq[1:k] in ([], ["rotate(scripted)"])
    assert seq[k + 1] == "clamp_drive(learned)"
    runs = [r for r in result.log if not r.option.startswith("take_over")]
    assert runs[0].steps > 0 and runs[k + 1].steps > 0 and runs[k + 1].distance > 0.4
    assert runs[k].subgoal in DIRECTIONS  # a corner: its Table 4.1 direction
    if k == 2:
        assert isinstance(runs[1].subgoal, float)  # the roll angle (fig. 4.1)
    assert all(r.ok for r in result.log)
    assert result.options()["clamp_drive(learned)"]["count"] == 2
    assert result.elements_visited[-1] == result.target


def test_a_stalling_learned_drive_falls_back_to_the_scripted_drive() -> None:
    impatient = build_registry()
    learned = impatient["clamp_drive"]
    assert isinstance(learned, LearnedClampDrive)
    learned.stall_time, learned.stall_distance = 0.2, 1.0  # nothing counts as progress
    result = run_hierarchy(preset("straight"), seed=0, registry=impatient)
    assert result.success and result.fallbacks == 1
    assert [r.option for r in result.log] == ["clamp_drive(learned)", "take_over(scripted)",
                                              "clamp_drive(scripted)"]
    first, _, second = result.log
    assert not first.ok and first.reason == "stalled"
    assert second.fallback and second.ok and second.distance > 0.5


def test_the_same_seed_gives_the_same_run(registry: Registry) -> None:
    a = run_hierarchy(preset("vertical-down"), seed=3, registry=registry).to_dict()
    b = run_hierarchy(preset("vertical-down"), seed=3, registry=registry).to_dict()
    for d in (a, b):
        d.pop("wall_time")
    assert a == b


def test_a_tee_branch_is_taken_with_the_binary_subgoal(registry: Registry) -> None:
    net = preset("tee-longitudinal", lead_out=8)  # the branch to the right (rotation 0)
    result = run_hierarchy(net, seed=0, registry=registry)
    assert result.success and result.fallbacks == 0
    turns = [r for r in result.log if r.option == "turn(scripted)"]
    assert len(turns) == 1 and turns[0].subgoal == "right"
    assert result.sequence()[0] == "clamp_drive(learned)"
    assert "clamp_drive(learned)" in result.sequence()[result.sequence().index("turn(scripted)"):]


def test_the_top_level_runs_on_a_windowed_world() -> None:
    from piratenav.sim.world import WindowConfig

    net = preset("straight")
    generations: list[int] = []
    result = run_hierarchy(net, seed=0, registry=build_registry(learned=False),
                           window=WindowConfig(radius=0.5, shift=0.2),
                           on_frame=lambda world: generations.append(world.generation))
    assert result.success and max(generations) >= 2
