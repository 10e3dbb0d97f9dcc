"""Train and ship a sub-policy: the operator's demonstrations, behaviour cloning, PPO, a card.

    python benchmarks/ship_policy.py AGENT demos  [--demos-dir DIR] [--noise STD]
    python benchmarks/ship_policy.py AGENT train  [--run DIR] [--timesteps N]
    python benchmarks/ship_policy.py AGENT select [--run DIR] [--episodes 50]
    python benchmarks/ship_policy.py AGENT ship   [--run DIR] [--model ZIP] [--episodes 200]
    python benchmarks/ship_policy.py AGENT card   [--baselines] [--dagger-log DAGGER.json ...]

``demos`` records the scripted operator's successful episodes (``piratenav demos``) with the
agent's recipe below (``--noise``: the robot executes the operator's action plus noise while
the label stays the operator's, DART; see :mod:`piratenav.rl.demos`); ``train`` clones them
into the policy and goes on with PPO, checkpointing (it resumes a run that has checkpoints);
``select`` evaluates the cloned start and every kept checkpoint with the mean action on
*selection* seeds (evaluation seed 1) and prints the best;
``ship`` evaluates one model on the *test* seeds (evaluation seed 0, never seen by training or
selection), with the mean action and sampled, beside the task baselines of
``results/task_baselines.json``, and copies it with ``card.json`` and ``card.md`` into
``src/piratenav/policies/AGENT/``; ``card`` rewrites card.md from card.json. Prints JSON. Every
evaluation uses the task's success as the next option needs it (``success_rule="held"``) with
domain randomisation on, as the baselines do.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "runs"
#: Evaluation seeds: ``ship`` reports on seed 0 (the baselines' seeds), ``select`` picks on 1.
TEST_SEED, SELECT_SEED = 0, 1
#: How every learned figure is judged (the baselines' env options).
EVAL_ENV: dict[str, Any] = {"randomize": True, "success_rule": "held"}

#: Per agent: env options of demos, training and evaluation; run overrides; demonstrations.
#: Cloning, then PPO from the cloned weights: the previous work's Table 6.1 column (γ = 0.99;
#: the tuned columns' γ of 0.792 / 0.9 make the end bonus invisible to a fine-tuned actor) at a
#: smaller step, a narrower exploration noise than a fresh policy's, and a value function
#: warmed up before the actor moves.
_FINE_TUNE: dict[str, Any] = {
    "hparams": "previous", "ppo.learning_rate": 1e-4, "ppo.log_std_init": -1.0, "bc.epochs": 30,
    "train.timesteps": 49_152, "train.checkpoint_every": 16_384, "train.keep_checkpoints": 4,
    "train.critic_warmup": 8_192}

#: Per agent: env options of demos, training and evaluation; run overrides; demonstrations.
RECIPES: dict[str, dict[str, Any]] = {
    # signed wheel speeds: with ``12``'s |v| the sampling noise alone drives the robot forward,
    # and a fine-tuned policy learns to rely on it (its mean action then stalls)
    "clamp-drive": {"env": {"randomize": True, "action_space": "12-signed"}, "demos": 100,
                    "overrides": dict(_FINE_TUNE)},
    # the per-step expert's episodes (``--expert``: the labeller of the DAgger rounds that
    # follow) with every joint a servo; the map's view of the bend; the previous action
    # hidden; both V's clamp margins (whether the task counts each clamped: the clones without
    # them pulled with neither V clamped); a narrow noise (std 0.1, no entropy bonus: with std
    # 0.37 PPO improved the noisy policy while its mean action got worse); a state MLP as
    # enter-turn's. (Until the DAgger back-turn, the shipped one was cloned from the operator
    # into the thesis's CNN and fine-tuned by PPO.)
    "back-turn": {"env": {"randomize": True, "action_space": "12-signed", "forced_clamp": False,
                          "map_state": True, "observe_previous_action": False,
                          "observe_clamp": True},
                  "demos": 100, "expert": True,
                  "overrides": {**_FINE_TUNE, "policy.model": "state-mlp",
                                "policy.mlp_hidden": [256, 256], "bc.epochs": 60,
                                "ppo.log_std_init": -2.3, "ppo.ent_coef": 0.0}},
    # ``moves``: the policy picks one of §4.2's swap moves each step and the per-step expert's
    # primitives give the setpoints (every clone in a setpoint space, 28 DAgger rounds, held
    # 0–3%: the moves' order was what failed); what the moves are decided on observed (the
    # swap turns, the V openings, the centredness), with the joints' velocities (has a
    # clamping V settled?), the wrapped roll errors and the previous action (the move the
    # robot was in: the expert reads it there); the per-step expert's episodes; a state MLP
    "rotate": {"env": {"randomize": True, "success_halves": "both", "action_space": "moves",
                       "observe_joint_velocities": True, "observe_roll_errors": True,
                       "observe_move_state": True, "observe_previous_action": True},
               "demos": 100, "expert": True,
               "overrides": {**_FINE_TUNE, "policy.model": "state-mlp",
                             "policy.mlp_hidden": [256, 256], "bc.epochs": 60,
                             "ppo.log_std_init": -2.3, "ppo.ent_coef": 0.0}},
    # a servo-held clamp joint and all six wheels (signed: the follow-the-leader pushes with
    # wheel 4 backward); the start rolled as the rotate option leaves it; the map's view of the
    # turn; the previous action hidden against cloning's copycat shortcut; the per-step
    # expert's episodes (its front clamp ends when the front V counts as clamped, which the
    # pose shows; until 2026-12-22 the operator's, whose clamp ends by time); both V's clamp
    # margins (the clamp the expert waits for); the narrow noise of back-turn; a state MLP
    # (the map state says where the robot is in the turn)
    "enter-turn": {"env": {"randomize": True, "action_space": "12-signed", "forced_clamp": False,
                           "tee_orientation": "random", "start_roll": "aligned",
                           "map_state": True, "observe_previous_action": False,
                           "observe_clamp": True},
                   "demos": 100, "expert": True,
                   "overrides": {**_FINE_TUNE, "policy.model": "state-mlp",
                                 "policy.mlp_hidden": [256, 256], "bc.epochs": 60,
                                 "ppo.log_std_init": -2.3, "ppo.ent_coef": 0.0}},
}


#: Per agent: the per-step expert that labels its demonstrations and DAgger rounds.
EXPERTS = {"enter-turn": "expert.EnterTurnExpert", "back-turn": "expert.BackTurnExpert",
           "rotate": "rotate_expert.RotateExpert"}


def _recipe(agent: str) -> dict[str, Any]:
    if agent not in RECIPES:
        raise SystemExit(f"agent: one of {', '.join(RECIPES)}")
    return RECIPES[agent]


def demos_dir(agent: str, args: argparse.Namespace) -> Path:
    return Path(args.demos_dir) if args.demos_dir else RUNS / "demos" / agent


def run_dir(agent: str, args: argparse.Namespace) -> Path:
    return Path(args.run) if args.run else RUNS / f"ship-{agent}"


def overrides(agent: str, args: argparse.Namespace) -> dict[str, Any]:
    r = _recipe(agent)
    out = {f"env.{k}": v for k, v in r["env"].items()}
    out.update(r["overrides"])
    out["train.demos"] = str(demos_dir(agent, args))
    out["train.seed"] = args.train_seed
    if args.timesteps is not None:
        out["train.timesteps"] = args.timesteps
    from piratenav.cli.args import assignments

    out.update(assignments(args.set))
    return out


def command_line(config: Any) -> str:
    """The ``piratenav train`` line that gives ``config``: every field that differs from the
    agent's defaults as a ``--set``."""
    from piratenav.rl.config import make_config

    base = make_config(config.agent).flat()
    flat = config.flat()
    skip = {"train.demos", "train.seed", "train.timesteps", "train.n_envs"}
    def value(v: Any) -> str:
        return v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))

    sets = " ".join(f"--set {k}={value(v)}"
                    for k, v in flat.items() if k not in skip and base.get(k) != v)
    demos = Path(str(config.train.demos))
    if demos.is_absolute() and demos.is_relative_to(ROOT):
        demos = demos.relative_to(ROOT)
    return (f"piratenav train {config.agent} --demos {demos} --timesteps "
            f"{config.train.timesteps} --seed {config.train.seed} --envs {config.train.n_envs} "
            f"{sets}")


def cmd_demos(agent: str, args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.rl.demos import record_demos

    from piratenav.cli.args import assignments

    r = _recipe(agent)
    # the recipe's env with the env.* of --set on top, as train has it
    env = {**r["env"], **{k[len("env."):]: v for k, v in assignments(args.set).items()
                          if k.startswith("env.")}}
    t0 = time.monotonic()
    result = record_demos(agent, args.demo_episodes or r["demos"], demos_dir(agent, args),
                          seed=args.demo_seed, max_attempts=r.get("demo_attempts"),
                          env_overrides=env, noise=args.noise,
                          noise_fraction=args.noise_fraction, expert=bool(r.get("expert")),
                          log=lambda line: print(line, file=sys.stderr))
    out = {k: v for k, v in result.items() if k != "episodes"}
    out["recorded"] = len(result["episodes"])
    out["wall_s"] = round(time.monotonic() - t0, 1)
    return out


def cmd_train(agent: str, args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.rl.config import make_config
    from piratenav.rl.train import latest_checkpoint, train

    out = run_dir(agent, args)
    if latest_checkpoint(out) is None:  # the cloned start is a checkpoint of its own
        config = make_config(agent, overrides(agent, args))
        train(config, out, timesteps=0, progress=False)
        steps = config.train.timesteps
    else:
        steps = args.timesteps
    return train(None, out, resume=True, timesteps=steps, progress=False).summary


def candidates(out: Path) -> list[tuple[int, Path]]:
    """(timesteps, model) of the cloned start and every kept checkpoint of a run, in order."""
    found = []
    for ckpt in (out / "checkpoints").glob("*"):
        state = ckpt / "state.json"
        if (ckpt / "model.zip").exists() and state.exists():
            found.append((int(json.loads(state.read_text())["timesteps"]), ckpt / "model.zip"))
    return sorted(found)


def eval_env(agent: str) -> dict[str, Any]:
    """The env options every evaluation of ``agent``'s policy runs with: :data:`EVAL_ENV` and
    the recipe's scenario."""
    return {**EVAL_ENV, **_recipe(agent)["env"]}


def _eval(agent: str, model: Path, episodes: int, seed: int, deterministic: bool,
          workers: int) -> dict[str, Any]:
    from piratenav.rl.evaluate import evaluate

    ev = evaluate(agent, policy=model, episodes=episodes, seed=seed, deterministic=deterministic,
                  env_overrides=eval_env(agent), workers=workers,
                  log=lambda line: print(line, file=sys.stderr))
    return {k: v for k, v in ev.items() if k != "policy"}


def _dagger_info(paths: list[Path], model: Path) -> dict[str, Any]:
    """The card's account of the DAgger rounds up to the round ``model`` comes from: the
    ``dagger.json`` at each of ``paths`` in order, each later one continuing from a round of the
    one before (its first learner; rounds numbered on)."""
    logs = [json.loads(p.read_text()) for p in paths]
    rounds: list[dict[str, Any]] = []
    for i, log in enumerate(logs):
        if i + 1 < len(logs):  # up to the round the next log continues from: its first
            # learner's round, or the round whose aggregate it adds to
            nxt = {Path(logs[i + 1]["policy"]).parent, Path(logs[i + 1]["demos"])}
            kept = [r for r in log["rounds"] if r["round"] <= next(
                (q["round"] for q in log["rounds"]
                 if Path(q["model"]).parent in nxt or Path(q.get("demos", "")) in nxt),
                len(log["rounds"]))]
        else:
            used = [r for r in log["rounds"] if Path(r["model"]).parent in model.parents]
            last = used[0]["round"] if used else len(log["rounds"])
            kept = [r for r in log["rounds"] if r["round"] <= last]
        offset = len(rounds)
        rounds += [{k: _round_value(r, k) for k in (
            "episodes", "decisions", "learner_success_rate", "aggregate_episodes",
            "aggregate_decisions", "rollout_wall_time", "clone_wall_time")}
            | {"round": r["round"] + offset}
            | ({"in_hierarchy": True, "networks": r["networks"],
                "routes_reached": r["routes_reached"]} if _in_hierarchy(r) else {})
            for r in kept]
    first = logs[0]
    return {"command": first.get("command"), "demos": first["demos"], "policy": first["policy"],
            **({"continued": [log.get("command") for log in logs[1:]]} if len(logs) > 1
               else {}),
            "rounds": rounds}


def _in_hierarchy(entry: dict[str, Any]) -> bool:
    """A round of ``benchmarks/dagger_hierarchy.py`` (the back half labelled in traverses)."""
    return bool(entry.get("in_hierarchy") or "back_halves" in entry)


def _round_value(entry: dict[str, Any], key: str) -> Any:
    """``key`` of a ``dagger.json`` round; a hierarchy round written before its log named its
    back halves ``episodes`` gets them, and its aggregate's steps, from its folder."""
    if key in entry:
        return entry[key]
    if key == "episodes":
        return entry["back_halves"]
    manifest = json.loads((Path(entry["demos"]) / "manifest.json").read_text())
    return int(sum(e["steps"] for e in manifest["episodes"]))


def _operator_part(manifest: dict[str, Any]) -> dict[str, Any]:
    """A DAgger aggregate's operator episodes (round 0): their count and replay rate."""
    if "dagger" not in manifest:
        return {}
    rows = [r for r in manifest["episodes"] if not r.get("round")]
    return {"operator_episodes": len(rows),
            "operator_replay_success_rate": round(
                sum(bool(r["replay_success"]) for r in rows) / max(1, len(rows)), 4)}


def cmd_select(agent: str, args: argparse.Namespace) -> dict[str, Any]:
    out = run_dir(agent, args)
    given = [(0, Path(m)) for m in args.candidates or []]
    if given:  # a folder of its own for the selection (the run's checkpoints are in one)
        out.mkdir(parents=True, exist_ok=True)
    rows = []
    for steps, model in given or candidates(out):
        ev = _eval(agent, model, args.episodes, SELECT_SEED, True, args.workers)
        rows.append({"timesteps": steps, "model": str(model),
                     "success_mean": ev["success_rate"],
                     "wrong_target_mean": ev.get("wrong_target_rate", 0.0)})
        if given:  # DAgger rounds: runs/.../round-R/bc/checkpoints/ckpt-0/model.zip
            rows[-1]["label"] = next((part for part in model.parts if part.startswith("round-")),
                                     str(model))
        print(json.dumps(rows[-1]), file=sys.stderr)
    best = max(rows, key=lambda r: (r["success_mean"] - r["wrong_target_mean"], -r["timesteps"]))
    result = {"agent": agent, "seed": SELECT_SEED, "episodes": args.episodes, "rows": rows,
              "best": best}
    (out / "selection.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def cmd_ship(agent: str, args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.policies import policy_dir
    from piratenav.rl.baselines import task_baselines
    from piratenav.rl.config import load_config
    from piratenav.rl.metrics import read_episodes, summarise

    out = run_dir(agent, args)
    if args.model:
        model = Path(args.model)
    else:
        sel = json.loads((out / "selection.json").read_text())
        model = Path(sel["best"]["model"])
    state_path = model.parent / "state.json"
    state = json.loads(state_path.read_text()) if state_path.exists() else {}
    config = load_config(str(out / "config.json"))
    manifest = json.loads((demos_dir(agent, args) / "manifest.json").read_text())
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    timesteps = int(state.get("timesteps", summary.get("timesteps", 0)))
    rows = [r for r in read_episodes(out / "episodes.csv") if r["timestep"] <= timesteps] \
        if (out / "episodes.csv").exists() else []
    mean = _eval(agent, model, args.episodes, TEST_SEED, True, args.workers)
    sampled = _eval(agent, model, args.episodes, TEST_SEED, False, args.workers)
    selection = json.loads((out / "selection.json").read_text()) \
        if (out / "selection.json").exists() else None
    dagger = _dagger_info([Path(p) for p in args.dagger_log], model) if args.dagger_log \
        else None
    card = {
        "agent": agent,
        "env_id": config.env_id,
        # picked and judged on its mean action: the top level deploys it so
        "deploy": "mean",
        "recipe": _recipe(agent),
        "config": config.model_dump(mode="json"),
        "flat_config": config.flat(),
        "demos": {"episodes": len(manifest["episodes"]), "attempts": manifest["attempts"],
                  "steps": int(sum(e["steps"] for e in manifest["episodes"])),
                  "operator_success_rate": manifest["operator_success_rate"],
                  "replay_success_rate": manifest["replay_success_rate"],
                  "seed": manifest["seed"], "env": manifest["env"],
                  "noise": manifest.get("noise"),
                  **({"labeller": manifest["labeller"]} if "labeller" in manifest else {}),
                  **_operator_part(manifest)},
        "timesteps": timesteps,
        "wall_time": float(state.get("wall_time", summary.get("wall_time", 0.0))),
        "machine": summary.get("machine", state.get("machine", "")),
        "seed": config.train.seed,
        "training": summarise(rows) if rows else None,
        "selection": selection,
        "dagger": dagger,
        "eval_env": eval_env(agent),
        "eval_mean": mean,
        "eval_sampled": sampled,
        "baselines": task_baselines(agent, "held"),
        "command": command_line(config),
        "eval_command": (f"piratenav eval {agent} --episodes {args.episodes} --seed {TEST_SEED} "
                         + " ".join(f"--set env.{k}={v}" for k, v in eval_env(agent).items())
                         + " --deterministic --json"),
    }
    ship = Path(args.ship_dir) if args.ship_dir else policy_dir(agent)
    ship.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(model, ship / "model.zip")
    (ship / "card.json").write_text(json.dumps(card, indent=1) + "\n")
    (ship / "card.md").write_text(card_md(card))
    return {"shipped": str(ship), "mean": mean["success_rate"],
            "sampled": sampled["success_rate"], "episodes": args.episodes}


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.1f}%"


def card_md(card: dict[str, Any]) -> str:
    from piratenav.tasks import agent_task

    agent = card["agent"]
    row = agent_task(agent)
    mean, sampled = card["eval_mean"], card["eval_sampled"]
    lines = [
        f"# {agent} policy",
        "",
        f"`{card['env_id']}`: {row.summary}. Success as the next option needs it "
        f"(`success_rule=held`), domain randomisation on; env options of training and "
        f"evaluation: `{json.dumps(card['recipe']['env'])}`.",
        "",
        "## Result",
        "",
        f"{mean['episodes']} fresh test episodes (evaluation seed {mean['seed']}, episode seeds "
        f"`{mean['episode_seeds']}`: odd, never a training seed; the model was picked on "
        f"evaluation seed {SELECT_SEED}).",
        "",
        "| policy | episodes | success | wrong target |",
        "|---|---|---|---|",
        f"| **this policy, mean action** | {mean['episodes']} | **{_pct(mean['success_rate'])}** | "
        f"{_pct(mean.get('wrong_target_rate'))} |",
        f"| this policy, sampled | {sampled['episodes']} | {_pct(sampled['success_rate'])} | "
        f"{_pct(sampled.get('wrong_target_rate'))} |",
    ]
    base = card.get("baselines", {}).get("rows", {})
    for name, b in base.items():
        lines.append(f"| {name} (baseline) | {b['episodes']} | {_pct(b['success_rate'])} | "
                     f"{_pct(b.get('wrong_target_rate'))} |")
    lines += [
        "",
        "The baselines come from `benchmarks/task_baselines.py` on the first "
        f"{max([b['episodes'] for b in base.values()] or [0])} of the same test seeds "
        "(`results/task_baselines.md`).",
        "",
        "By configuration (mean action / sampled):",
        "",
        "| configuration | episodes | mean action | sampled | "
        + " | ".join(base) + " |",
        "|---|---|---|---|" + "---|" * len(base),
    ]
    for key, v in mean.get("breakdown", {}).items():
        s = sampled.get("breakdown", {}).get(key, {})
        cells = [_pct(((b.get("groups") or {}).get(key) or {}).get("success_rate"))
                 for b in base.values()]
        lines.append(f"| {key} | {v['episodes']} | {_pct(v['success_rate'])} | "
                     f"{_pct(s.get('success_rate'))} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Failures (mean action): {mean.get('failures') or 'none'}.",
        "",
        "## How it was trained",
        "",
    ]
    d = card["demos"]
    noise = d.get("noise") or {}
    noisy = (f", the robot executing the operator's action plus Gaussian noise of std "
             f"{noise['std']:g} on {_pct(noise['fraction'])} of the steps, labelled with the "
             "operator's own action" if noise.get("std") else "")
    expert = EXPERTS.get(agent, "expert.EnterTurnExpert")
    by_expert = d.get("labeller") == "expert"
    role = "expert" if by_expert else "operator"
    who, how = (("The per-step expert's", f"`piratenav demos --expert`, `piratenav.envs."
                                        f"{expert}`") if by_expert
                else ("The scripted operator's", "`piratenav demos`"))
    lines.append(
        f"1. {who} successful episodes, recorded in the task's own observation "
        f"and action space ({how}{noisy}): "
        f"{d.get('operator_episodes', d.get('episodes'))} of "
        f"{d.get('attempts')} tried ({role} success "
        f"{_pct(d.get('operator_success_rate'))}; "
        f"{_pct(d.get('operator_replay_success_rate', d.get('replay_success_rate')))} of them "
        "also succeed replayed through `env.step`).")
    dg = card.get("dagger")
    lines.append(
        f"2. Behaviour cloning of their actions ({card['config']['bc']['epochs']} epochs, "
        "log-likelihood of the labelled action under the policy's Gaussian; the value head "
        "regresses the demonstrations' returns).")
    if dg:
        rounds = dg["rounds"]
        lines.append(
            f"   Then **DAgger** (Ross, Gordon & Bagnell 2011), {len(rounds)} rounds "
            f"(`benchmarks/dagger_traverse.py --agent {agent}`): each rolls the current clone "
            f"out with its mean action on {rounds[0]['episodes']} fresh training-side "
            "scenarios, labels every state it visits with the per-step expert "
            f"(`piratenav.envs.{expert}`), adds them to everything before and "
            "clones again. The learner's own success on its roll-outs, round by round: "
            + ", ".join(_pct(r["learner_success_rate"]) for r in rounds)
            + f"; the last aggregate holds {rounds[-1]['aggregate_episodes']} episodes, "
            f"{rounds[-1]['aggregate_decisions']:,} labelled steps; "
            f"{sum(r['rollout_wall_time'] + r['clone_wall_time'] for r in rounds) / 60:.1f} min "
            "of roll-outs and cloning.")
        inside = [r for r in rounds if r.get("in_hierarchy")]
        if inside:
            lines.append(
                ("   The last round ran" if len(inside) == 1
                 else f"   The last {len(inside)} rounds ran") + " **inside the hierarchy** "
                "(`benchmarks/dagger_hierarchy.py`): the rules top level with every shipped "
                "sub-policy and the current clone as the back half, no scripted fallback, over "
                f"{inside[0]['networks'][1] - inside[0]['networks'][0] + 1} fresh training "
                "networks a round (§5.3.4's: 5 segments, half the bends transversal tees; "
                "seeds " + ", ".join(f"{r['networks'][0]}–{r['networks'][1]}" for r in inside)
                + "), every step of every back half labelled by the same expert on the "
                "hierarchy's route: the states the top level hands the back half over in. "
                "Routes reached per round: "
                + ", ".join(f"{r['routes_reached']}/{r['networks'][1] - r['networks'][0] + 1}"
                            for r in inside) + ".")
    tr = card.get("training") or {}
    if card["timesteps"]:
        lines.append(
            f"3. PPO from the cloned weights: this model is the one at **{card['timesteps']:,} "
            f"PPO steps**, {card['wall_time'] / 60:.1f} min of training wall time on "
            f"{card['machine']}"
            + (f" (training episodes' success {_pct(tr.get('success_rate'))} over "
               f"{tr.get('episodes')} episodes)" if tr else "") + ".")
    elif dg:
        lines.append(
            f"3. **No PPO step**: this model is a DAgger round's clone "
            f"({card['wall_time'] / 60:.1f} min of cloning on {card['machine']}).")
    else:
        lines.append(
            f"3. **No PPO step**: this model is the cloned start ({card['wall_time'] / 60:.1f} "
            f"min of cloning on {card['machine']}); PPO from it did worse on the selection "
            "seeds (below).")
    if card.get("selection"):
        sel = card["selection"]
        lines.append(
            f"4. Picked with the mean action on {sel['episodes']} selection episodes "
            f"(evaluation seed {sel['seed']}) among "
            + ("the DAgger rounds' clones: " if any(r.get("label") for r in sel["rows"])
               else "the cloned start and the checkpoints: ")
            + ", ".join(f"{r.get('label') or format(r['timesteps'], ',') + ' steps'} "
                        f"{_pct(r['success_mean'])}" for r in sel["rows"]) + ".")
    if "in_hierarchy" in card:
        lines += ["", "## In the hierarchy", "",
                  ("The top level's option uses this policy." if card["in_hierarchy"] else
                   "The top level's option does **not** use this policy by default "
                   "(`\"in_hierarchy\": false`): there it does worse than the scripted move. "
                   "Give its path to `build_registry(policies=...)`, or run "
                   "`benchmarks/traverse_table.py --configs rules/every-learned/fallback`, to "
                   "drive with it.")
                  + (f" {card['hierarchy_note']}" if card.get("hierarchy_note") else "")]
    lines += ["", "| parameter | value |", "|---|---|"]
    for k, v in card["flat_config"].items():
        lines.append(f"| `{k}` | `{v}` |")
    lines += ["", "```", f"python benchmarks/ship_policy.py {agent} demos"
              + (f" --noise {noise['std']:g} --noise-fraction {noise['fraction']:g}"
                 if noise.get("std") else ""),
              f"python benchmarks/ship_policy.py {agent} train"]
    if dg and dg.get("command"):
        lines += [dg["command"]]
    lines += [f"python benchmarks/ship_policy.py {agent} select",
              f"python benchmarks/ship_policy.py {agent} ship",
              "# the same by hand:", card["command"], card["eval_command"], "```", ""]
    return "\n".join(lines)


def cmd_card(agent: str, args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.policies import policy_dir

    ship = Path(args.ship_dir) if args.ship_dir else policy_dir(agent)
    card = json.loads((ship / "card.json").read_text())
    if args.dagger_log:  # refresh the DAgger account and the operator's share of the demos
        model = Path(card["selection"]["best"]["model"]) if card.get("selection") else ship
        card["dagger"] = _dagger_info([Path(p) for p in args.dagger_log], model)
        manifest = json.loads((demos_dir(agent, args) / "manifest.json").read_text())
        card["demos"].update(_operator_part(manifest))
        (ship / "card.json").write_text(json.dumps(card, indent=1) + "\n")
    if args.baselines:  # the task's baseline rows measured again (results/task_baselines)
        from piratenav.rl.baselines import task_baselines

        card["baselines"] = task_baselines(agent, "held")
        (ship / "card.json").write_text(json.dumps(card, indent=1) + "\n")
    if args.in_hierarchy is not None:
        card["in_hierarchy"] = args.in_hierarchy == "yes"
        if args.hierarchy_note:
            card["hierarchy_note"] = args.hierarchy_note
        (ship / "card.json").write_text(json.dumps(card, indent=1) + "\n")
    (ship / "card.md").write_text(card_md(card))
    return {"card": str(ship / "card.md")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agent", choices=tuple(RECIPES))
    parser.add_argument("command", choices=("demos", "train", "select", "ship", "card"))
    parser.add_argument("--demos-dir", help="demonstrations folder (default runs/demos/AGENT)")
    parser.add_argument("--run", help="run folder (default runs/ship-AGENT)")
    parser.add_argument("--model", help="ship this model.zip instead of select's best")
    parser.add_argument("--candidates", nargs="+", metavar="MODEL.zip",
                        help="select: judge these models (e.g. DAgger rounds' clones) instead "
                             "of the run's checkpoints; the selection is written into --run")
    parser.add_argument("--ship-dir", help="ship into this folder (default: the package's "
                        "policies/AGENT)")
    parser.add_argument("--timesteps", type=int, help="PPO steps (default: the recipe's)")
    parser.add_argument("--in-hierarchy", choices=("yes", "no"),
                        help="card: whether the top level's option uses this policy (no: it "
                             "does worse than the scripted move there; measure with "
                             "benchmarks/traverse_table.py)")
    parser.add_argument("--hierarchy-note", help="card: the measurement behind --in-hierarchy")
    parser.add_argument("--baselines", action="store_true",
                        help="card: take the baseline rows from results/task_baselines.json "
                             "again (measured after the ship)")
    parser.add_argument("--dagger-log", action="append", metavar="DAGGER.json",
                        help="ship: the dagger.json of the DAgger rounds the model comes from "
                             "(benchmarks/dagger_traverse.py), for the card; again for a run "
                             "that continued an earlier one's round (in order)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="train: a config field on top of the recipe (repeatable)")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--train-seed", type=int, default=0)
    parser.add_argument("--demo-episodes", type=int,
                        help="demos: record this many (default: the recipe's)")
    parser.add_argument("--demo-seed", type=int, default=0)
    from piratenav.cli.rl import add_noise_options

    add_noise_options(parser)
    args = parser.parse_args()
    fn = {"demos": cmd_demos, "train": cmd_train, "select": cmd_select, "ship": cmd_ship,
          "card": cmd_card}[args.command]
    print(json.dumps(fn(args.agent, args)))


if __name__ == "__main__":
    main()
