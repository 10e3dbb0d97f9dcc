"""The learned rotate and turn adapters (piratenav.hierarchy.options) over tiny untrained
policies: the registry picks them, they run to an Outcome on presets, a failed one falls back,
a wrong-outlet subgoal is refused, a card's ``deploy`` field sets mean or sampled actions, and
the learned share counts the route a learned option drove last."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from piratenav.control import ScriptedController
from piratenav.errors import InputError
from piratenav.hierarchy import (
    LearnedClampDrive,
    LearnedRotate,
    LearnedTurn,
    OptionContext,
    OptionRun,
    Registry,
    ScriptedTurn,
    Situation,
    build_registry,
    run_hierarchy,
    subgoal_of,
)
from piratenav.hierarchy.traverse import HierarchyResult, last_drivers
from piratenav.pipes.presets import preset
from piratenav.pipes.route import RouteLine, plan_scripted_route, route_line
from piratenav.sim.world import build_world

#: The env options the policies ship with (issue 14's recipes), on untrained weights.
ENV = {"rotate": {"env.success_halves": "both", "env.randomize": True},
       "enter-turn": {"env.action_space": "12", "env.forced_clamp": False,
                      "env.tee_orientation": "random", "env.randomize": True},
       "back-turn": {"env.randomize": True}}


@pytest.fixture(scope="module")
def policies(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path | None]:
    from piratenav.rl.config import make_config
    from piratenav.rl.train import train

    root = tmp_path_factory.mktemp("policies")
    out: dict[str, Path | None] = {}
    for agent, env in ENV.items():
        run = train(make_config(agent, {**env, "train.timesteps": 0, "train.n_envs": 1,
                                        "ppo.n_steps": 64, "ppo.batch_size": 32}),
                    root / agent, progress=False)
        out[agent] = run.run_dir
    return out


@pytest.fixture(scope="module")
def registry(policies: dict[str, Path | None]) -> Registry:
    reg = build_registry(policies=policies)
    for name in ("rotate", "turn"):
        reg[name].stall_time = 2.0  # type: ignore[attr-defined]  # untrained: give up soon
    return reg


def _ctx(name: str, lead_out: int = 6) -> tuple[OptionContext, RouteLine]:
    net = preset(name, lead_out=lead_out)
    route = route_line(net, plan_scripted_route(net)[0])
    return OptionContext(ScriptedController(build_world(net), route),
                         np.random.default_rng(0)), route


def test_the_registry_picks_the_learned_adapters_of_the_given_policies(
        registry: Registry, policies: dict[str, Path | None]) -> None:
    assert isinstance(registry["rotate"], LearnedRotate)
    assert isinstance(registry["turn"], LearnedTurn)
    assert isinstance(registry["clamp_drive"], LearnedClampDrive)  # the shipped one
    assert registry.describe() == {"clamp_drive": "clamp_drive(learned)",
                                   "rotate": "rotate(learned)", "turn": "turn(learned)"}
    assert str(policies["rotate"]) in registry.why["rotate"]
    assert str(policies["enter-turn"]) in registry.why["turn"]
    assert str(policies["back-turn"]) in registry.why["turn"]
    turn = registry["turn"]
    assert isinstance(turn, LearnedTurn)
    # each policy acts through the task built from its own env config
    c = turn.entering.task.config
    assert (c.action_space, c.forced_clamp, c.tee_orientation) == ("12", False, "random")
    assert turn.entering.task.action_space.shape == (12,)
    rotate = registry["rotate"]
    assert isinstance(rotate, LearnedRotate)
    assert rotate.sub.task.config.success_halves == "both"
    for sub in (*turn.subs.values(), rotate.sub):
        assert sub.model.observation_space["state"].shape == \
            sub.task.observation_space["state"].shape
        assert sub.deterministic  # the new options deploy their mean action
    # the shipped clamp drive acts as its card says
    from piratenav.policies import card
    assert registry["clamp_drive"].deterministic == (  # type: ignore[attr-defined]
        card("clamp-drive").get("deploy") == "mean")
    # half of the turn's policies is not enough
    half = build_registry(available=["clamp-drive"], policies={"enter-turn":
                                                               policies["enter-turn"]})
    assert isinstance(half["turn"], ScriptedTurn)
    assert "no shipped policy for back-turn" in half.why["turn"]


def test_a_card_deploy_field_picks_mean_or_sampled_actions(tmp_path: Path,
                                                           policies: dict[str, Path | None]
                                                           ) -> None:
    from piratenav import policies as shipped

    def shipped_like(agent: str, source: Path, config: dict, deploy: object) -> Path:
        folder = tmp_path / f"{agent}-{deploy}"
        folder.mkdir()
        shutil.copyfile(source, folder / "model.zip")
        (folder / "card.json").write_text(json.dumps({"config": config, "deploy": deploy}))
        return folder

    rotate = policies["rotate"]
    assert rotate is not None
    config = json.loads((rotate / "config.json").read_text())
    sampled = shipped_like("rotate", rotate / "model.zip", config, "sampled")
    assert not LearnedRotate(sampled).sub.deterministic
    assert LearnedRotate(sampled, deterministic=True).sub.deterministic  # the caller wins
    with pytest.raises(InputError, match="must be 'mean' or 'sampled'") as err:
        LearnedRotate(shipped_like("rotate", rotate / "model.zip", config, "greedy"))
    assert err.value.field == "deploy"
    card = shipped.card("clamp-drive")
    mean = shipped_like("clamp-drive", shipped.shipped_policy("clamp-drive"), card["config"],
                        "mean")
    assert LearnedClampDrive(mean).deterministic


def test_learned_rotate_and_turn_run_to_outcomes_and_fall_back(registry: Registry) -> None:
    result = run_hierarchy(preset("tee-horizontal", lead_out=2), seed=0, registry=registry,
                           retries=0)
    runs = {r.option: r for r in result.log}
    for label in ("rotate(learned)", "turn(learned)"):
        assert label in runs and runs[label].steps > 0 and runs[label].reason
    assert runs["turn(learned)"].subgoal in ("left", "right")
    # the untrained policies stall: each failure hands over to its scripted move, the turn's
    # from the stop point before the tee (backed up and rolled there)
    assert result.success and result.fallbacks == 2 and result.recoveries == 0
    assert not runs["rotate(learned)"].ok and not runs["turn(learned)"].ok
    seq = result.sequence()
    k = seq.index("turn(learned)")
    assert seq[k + 1:] in (["back_up(scripted)", "rotate(scripted)", "turn(scripted)"],
                           ["back_up(scripted)", "turn(scripted)"], ["turn(scripted)"])
    assert [r.fallback for r in result.log if r.option == "turn(scripted)"] == [True]
    assert 0.0 < result.learned_share < 0.5  # the scripted turn drove the tee and beyond
    # without fallbacks the failed learned turn ends the run with its reason
    stopped = run_hierarchy(preset("corner", lead_out=2), seed=0, registry=registry,
                            retries=0, fallback=False)
    assert not stopped.success and stopped.fallbacks == 0
    assert stopped.reason.startswith(("rotate(learned) ", "turn(learned) enter_turn "))


def test_the_learned_back_half_leaves_the_bend_the_scripted_enter_half_entered(
        registry: Registry) -> None:
    ctx, route = _ctx("tee-horizontal")
    bend, ctl = route.bends[0], ctx.ctl
    turn = registry["turn"]
    assert isinstance(turn, LearnedTurn)
    situation = Situation("turn", route.line.length - ctl.cfg.end_margin, 0.0, bend,
                          subgoal_of(ctl.world.network, bend))
    ctl.begin()
    ctl.drive_to(bend.s_entry - ctl.cfg.roll_clearance)
    ctl.roll_for(bend)
    assert turn.can_start(ctx, situation)
    assert not turn.can_start(ctx, Situation("turn", situation.s_goal, 0.0, None, "left"))
    assert ScriptedTurn().enter(ctx, situation).ok
    assert not turn.can_start(ctx, situation)  # the front is in the tee: no enter-turn now
    assert ctl.rear_s < bend.s_exit  # the rear is still in the tee
    ticks = ctl.ticks
    outcome = turn.back(ctx, situation)
    assert outcome.steps == ctl.ticks - ticks > 0 and outcome.reason in ("cleared", "stalled",
                                                                         "timeout")


@pytest.mark.parametrize("half", ["run", "enter"])
def test_a_learned_turn_given_a_subgoal_for_another_outlet_refuses(registry: Registry,
                                                                   half: str) -> None:
    ctx, route = _ctx("tee-horizontal")
    bend = route.bends[0]
    other = "right" if subgoal_of(ctx.ctl.world.network, bend) == "left" else "left"
    ticks = ctx.ctl.ticks
    with pytest.raises(InputError, match="subgoal") as err:
        getattr(registry["turn"], half)(ctx, Situation("turn", route.line.length, 0.0, bend,
                                                       other))
    assert "the route leaves by" in str(err.value) and ctx.ctl.ticks == ticks  # nothing ran


def _run(option: str, s_start: float, distance: float) -> OptionRun:
    return OptionRun(option, 0.0, 1.0, s_start, distance, 0, True, "", 1)


def test_the_learned_share_counts_the_route_a_learned_option_drove_last() -> None:
    log = [_run("clamp_drive(learned)", 0.0, 1.0),
           _run("take_over(scripted)", 1.0, -0.01),
           _run("turn(learned)", 0.99, 0.31),  # into the bend, then it failed
           _run("back_up(scripted)", 1.3, -0.3),
           _run("turn(scripted)", 1.0, 0.5),  # the fallback drove the bend again
           _run("clamp_drive(learned)", 1.5, 0.5)]
    pieces = last_drivers(log)
    # the learned turn keeps the centimetre nobody drove after it
    assert [learned for _, _, learned in pieces] == [True, True, False, True]
    assert [x for p in pieces for x in p[:2]] == pytest.approx([0.0, 0.99, 0.99, 1.0, 1.0,
                                                                1.5, 1.5, 2.0])
    result = HierarchyResult(success=True, reason="reached target", sim_time=1.0, distance=2.0,
                             elements_visited=[], route=[], target=0, start_roll=0.0, seed=0,
                             log=log, fallbacks=1, registry={}, why={})
    assert result.learned_distance == pytest.approx(1.5)  # the plain sum would say 1.81
    assert result.to_dict()["learned_share"] == pytest.approx(0.75)


def test_the_learned_top_levels_env_runs_the_learned_halves_apart(registry: Registry) -> None:
    from piratenav.hierarchy.traverse_env import TraverseEnv

    env = TraverseEnv(segments=1, options="learned")
    env.registry = registry
    net = preset("tee-horizontal", lead_out=2)
    obs, _ = env.reset(seed=0, options={"network": net, "run_seed": 0})
    bend = env._bends[0]
    goal = subgoal_of(net, bend)
    slot = goal if isinstance(goal, int) else (6 if goal == "left" else 7)
    env.step(np.array([0, 0]))  # drive to the stop point before the tee
    ticks = env.top.ctl.ticks
    obs, _, terminated, _, info = env.step(np.array([2, slot]))
    # the untrained enter-turn stalls: the step ran it and reports the failure
    assert not terminated and info["option"] == "enter_turn"
    assert env.top.ctl.ticks > ticks and obs["state"][-1] == 0.0


def test_a_shipped_policy_whose_card_says_not_in_hierarchy_stays_scripted(
        monkeypatch: pytest.MonkeyPatch, policies: dict[str, Path | None]) -> None:
    from piratenav import policies as shipped

    real_card = shipped.card
    monkeypatch.setattr(shipped, "available",
                        lambda: ["back-turn", "clamp-drive", "enter-turn"])
    monkeypatch.setattr(shipped, "card", lambda agent: {"in_hierarchy": False}
                        if agent == "enter-turn" else real_card(agent))
    reg = build_registry()
    assert isinstance(reg["turn"], ScriptedTurn)
    assert "enter-turn policy does not beat the scripted move" in reg.why["turn"]
    given = build_registry(policies={"enter-turn": policies["enter-turn"]})
    assert isinstance(given["turn"], LearnedTurn)  # a path given: used


def _untrained(agent: str, root: Path, env: dict) -> Path:
    """An untrained policy of ``agent`` with domain randomisation and the ``env.*`` given: the
    action space a per-step expert labels."""
    from piratenav.rl.config import make_config
    from piratenav.rl.train import train

    return train(make_config(agent, {"env.randomize": True, **env, "train.timesteps": 0,
                                     "train.n_envs": 1, "ppo.n_steps": 64,
                                     "ppo.batch_size": 32}),
                 root / agent, progress=False).run_dir


def _rolled_before_the_tee(observer: object) -> tuple[OptionContext, Situation]:
    """A horizontal tee's run, the robot driven to before the tee and rolled for it by the
    scripted moves, ``observer`` watching the learned options; the turn's situation."""
    ctx, route = _ctx("tee-horizontal")
    ctx.observer = observer  # type: ignore[assignment]
    bend, ctl = route.bends[0], ctx.ctl
    situation = Situation("turn", route.line.length - ctl.cfg.end_margin, 0.0, bend,
                          subgoal_of(ctl.world.network, bend))
    ctl.begin()
    ctl.drive_to(bend.s_entry - ctl.cfg.roll_clearance)
    ctl.roll_for(bend)
    return ctx, situation


def test_the_back_half_labeller_records_the_learned_half_with_the_experts_labels(
        policies: dict[str, Path | None], tmp_path: Path) -> None:
    """DAgger in the hierarchy (piratenav.rl.hierarchy_dagger): an observer sees every step of
    the learned back half; each observation gets the per-step back-turn expert's label on the
    hierarchy's route, beside the action the learner executed and the task's reward."""
    from piratenav.envs.expert import BackTurnExpert
    from piratenav.rl.hierarchy_dagger import BackHalfLabeller

    # the expert's action space: every joint a servo (the shipped back-turn's recipe)
    back = _untrained("back-turn", tmp_path, {"env.forced_clamp": False,
                                              "env.action_space": "12-signed"})
    registry = build_registry(policies={**policies, "back-turn": back})
    registry["turn"].stall_time = 2.0  # type: ignore[attr-defined]

    labeller = BackHalfLabeller()
    ctx, situation = _rolled_before_the_tee(labeller)
    bend, ctl = situation.bend, ctx.ctl
    assert ScriptedTurn().enter(ctx, situation).ok  # scripted: nothing recorded
    assert labeller.episodes == []
    turn = registry["turn"]
    outcome = turn.back(ctx, situation)  # type: ignore[attr-defined]
    (rec,) = labeller.episodes
    every = round(turn.leaving.task.config.control_dt / ctl.cfg.control_dt)  # type: ignore
    assert len(rec.obs) == len(rec.actions) == len(rec.executed) == len(rec.rewards) \
        == outcome.steps // every
    assert rec.success == outcome.ok and rec.ended_by == outcome.reason
    assert all(np.all(np.abs(a) <= 1.0) for a in rec.actions)
    assert not np.allclose(np.stack(rec.actions), np.stack(rec.executed))  # untrained learner
    assert rec.obs[0]["state"].shape == turn.leaving.task.observation_space["state"].shape
    assert isinstance(labeller._expert, BackTurnExpert)
    assert labeller._expert.bend.element == bend.element


def test_the_enter_half_labeller_labels_with_the_enter_turn_expert_on_the_route(
        policies: dict[str, Path | None], tmp_path: Path) -> None:
    from piratenav.envs.expert import EnterTurnExpert
    from piratenav.rl.hierarchy_dagger import HalfLabeller

    enter = _untrained("enter-turn", tmp_path, {"env.forced_clamp": False,
                                                "env.action_space": "12-signed",
                                                "env.start_roll": "aligned",
                                                "env.tee_orientation": "random"})
    registry = build_registry(policies={**policies, "enter-turn": enter})
    turn = registry["turn"]
    turn.stall_time = 1.0  # type: ignore[attr-defined]
    labeller = HalfLabeller("enter-turn")
    ctx, situation = _rolled_before_the_tee(labeller)
    bend = situation.bend
    outcome = turn.enter(ctx, situation)  # type: ignore[attr-defined]
    (rec,) = labeller.episodes
    assert len(rec.actions) == len(rec.executed) > 0 and rec.ended_by == outcome.reason
    assert isinstance(labeller._expert, EnterTurnExpert)
    assert labeller._expert.bend.element == bend.element
    assert labeller._expert.phase() in EnterTurnExpert.PHASES
    with pytest.raises(InputError, match="agent"):
        HalfLabeller("rotate")
