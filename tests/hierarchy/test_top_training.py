"""The top level as a trainable agent (``traverse``): its config defaults, the rules walker's
demonstrations, cloning them into a PPO policy on the MultiDiscrete action, evaluation, and
``piratenav traverse --top learned`` with the shipped policy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from piratenav.cli import main
from piratenav.errors import InputError
from piratenav.pipes.presets import preset
from piratenav.rl.config import AGENTS, make_config

#: Two short segments (as the env tests): a few options to the target.
SMALL = dict(segments=2, first_length=4, min_length=2, max_length=2, options="scripted")


def test_the_top_level_has_its_own_defaults_and_keeps_the_tasks_defaults() -> None:
    assert AGENTS[-1] == "traverse"
    c = make_config("traverse")
    assert c.env_id == "piratenav/Traverse-v0" and c.policy.model == "state-mlp"
    assert (c.ppo.n_steps, c.ppo.batch_size, c.train.n_envs) == (64, 32, 1)
    assert c.bc.epochs == 200 and c.ppo.gamma == 0.95
    assert make_config("traverse", {"hparams": "previous"}).ppo.learning_rate == 1e-4
    c = make_config("traverse", {"ppo.n_steps": 128, "env.segments": 3})
    assert c.ppo.n_steps == 128 and c.env == {"segments": 3}
    d = make_config("clamp-drive")  # the tasks' defaults are untouched
    assert (d.ppo.n_steps, d.train.n_envs, d.bc.epochs) == (1024, 2, 10)
    with pytest.raises(InputError, match=r"^env\.bends: unknown option for TraverseConfig"):
        make_config("traverse", {"env.bends": 2})
    with pytest.raises(InputError, match=r"^env\.segments: must be a positive integer"):
        make_config("traverse", {"env.segments": 0})


@pytest.fixture(scope="module")
def demos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from piratenav.rl.demos import record_demos

    out = tmp_path_factory.mktemp("top") / "demos"
    manifest = record_demos("traverse", 1, out, env_overrides=SMALL, max_attempts=3)
    assert manifest["agent"] == "traverse" and len(manifest["episodes"]) == 1
    return out


def test_the_walkers_demonstrations_are_option_and_subgoal_indices(demos: Path) -> None:
    from piratenav.hierarchy.traverse_env import OPTION_NAMES
    from piratenav.rl.demos import load_demos

    manifest, episodes = load_demos(demos, "traverse")
    assert manifest["env_config"]["segments"] == 2 and manifest["replay_success_rate"] == 1.0
    ep = episodes[0]
    acts = ep["actions"].astype(int)
    assert acts.shape[1] == 2 and len(ep["obs_state"]) == len(acts) == len(ep["rewards"])
    assert ep["obs_image"].shape[1:] == (64, 64, 3)
    names = [OPTION_NAMES[a] for a in acts[:, 0]]
    assert names[0] == "clamp_drive" and "enter_turn" in names
    assert ep["rewards"][-1] > 5.0  # ended at the target
    with pytest.raises(InputError, match="^--demos: .* holds traverse demonstrations, not rotate"):
        load_demos(demos, "rotate")


def test_cloning_the_walker_reproduces_its_decisions(demos: Path, tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    from piratenav.rl.demos import load_demos
    from piratenav.rl.train import train

    config = make_config("traverse", {f"env.{k}": v for k, v in SMALL.items()}
                         | {"train.demos": str(demos), "train.timesteps": 0})
    result = train(config, tmp_path / "run", progress=False)
    assert result.timesteps == 0
    model = PPO.load(tmp_path / "run" / "model.zip", device="cpu")
    _, (ep,) = load_demos(demos, "traverse")
    for image, state, action in zip(ep["obs_image"], ep["obs_state"], ep["actions"]):
        predicted, _ = model.predict({"image": image, "state": state}, deterministic=True)
        assert np.array_equal(predicted, action.astype(int))
        blind, _ = model.predict({"image": np.zeros_like(image), "state": state},
                                 deterministic=True)
        assert np.array_equal(blind, predicted)  # the state MLP does not read the image
    assert result.summary["bc"]["nll"] < 0.5  # the cloning's last epoch, in the summary


def test_the_top_level_evaluates_and_refuses_export(tmp_path: Path) -> None:
    from piratenav.rl.evaluate import evaluate

    path = tmp_path / "top.zip"
    _untrained_top(path)
    result = evaluate("traverse", policy=path, episodes=1, deterministic=True,
                      env_overrides={**SMALL, "max_options": 3})
    assert result["episodes"] == 1 and result["agent"] == "traverse"
    assert result["mean_distance"] >= 0.0  # the env reports the distance driven
    from piratenav.rl.export import export_onnx

    with pytest.raises(InputError, match=r"^--policy: only continuous \(Box\) action spaces"):
        export_onnx("traverse", tmp_path / "top.onnx", policy=path)


def _untrained_top(path: Path) -> None:
    from stable_baselines3 import PPO

    from piratenav.hierarchy.traverse_env import TraverseEnv
    from piratenav.rl.policies import policy_spec

    config = make_config("traverse")
    policy, kwargs = policy_spec(config.policy)
    PPO(policy, TraverseEnv(**SMALL), policy_kwargs=kwargs, n_steps=4, batch_size=4,
        device="cpu", seed=0).save(path)


def test_the_shipped_top_level_drives_a_network_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "corner.json"
    preset("corner", lead_out=2).save(path)
    assert main(["traverse", str(path), "--top", "learned", "--options", "scripted",
                 "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["success"] is True and out["top"] == "learned"
    assert out["elements_visited"][-1] == out["target"]
    assert any(name.startswith("turn(") or name.startswith("rotate(") or
               name.startswith("clamp_drive(") for name in out["options"])


def test_sampling_is_for_the_learned_top_level_only(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "corner.json"
    preset("corner").save(path)
    assert main(["traverse", str(path), "--sample"]) == 2
    assert capsys.readouterr().err.strip() == (
        "piratenav: error: --sample: samples the learned top level's actions; give --top "
        "learned")


def test_ppo_trains_the_top_level_from_the_command_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sets = [f"env.{k}={v}" for k, v in SMALL.items()] + [
        "env.max_options=4", "ppo.n_steps=8", "ppo.batch_size=8", "ppo.n_epochs=1"]
    args = ["train", "traverse", "--timesteps", "8", "--out", str(tmp_path / "run"),
            "--no-progress"]
    for item in sets:
        args += ["--set", item]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["agent"] == "traverse" and out["timesteps"] == 8
    assert (tmp_path / "run" / "model.zip").is_file()
    assert out["training"]["episodes"] >= 2  # at most four options an episode


def test_the_shipped_top_level_has_a_card() -> None:
    from piratenav.policies import card, shipped_policy

    assert shipped_policy("traverse").stat().st_size < 2**20
    c = card("traverse")
    for key in ("config", "timesteps", "wall_time", "machine", "seed", "demos", "eval",
                "command"):
        assert key in c
    assert c["config"]["agent"] == "traverse" and c["demos"]["episodes"] >= 50
    mean = c["eval"]["learned-top/scripted/mean"]
    assert mean["runs"] >= 50 and mean["rules_same_networks"]["runs"] == mean["runs"]
    assert "learned-top/scripted/sampled" in c["eval"]


def test_dagger_labels_the_learners_states_with_the_walkers_decisions(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    from piratenav.hierarchy.traverse_env import TraverseEnv, rules_action
    from piratenav.rl.demos import record_top_episode

    path = tmp_path / "top.zip"
    _untrained_top(path)
    model = PPO.load(path, device="cpu")
    rec = record_top_episode(TraverseEnv(**SMALL), 5, model)
    labels, executed = np.stack(rec.actions), np.stack(rec.executed)
    assert len(rec.obs) == len(labels) == len(executed) == len(rec.rewards) >= 2
    env = TraverseEnv(**SMALL)  # the same seed and the executed actions: the same states
    obs, _ = env.reset(seed=5)
    for seen, label, act in zip(rec.obs, labels, executed):
        assert np.array_equal(obs["state"], seen["state"])
        assert np.array_equal(rules_action(env), label)
        assert np.array_equal(model.predict(obs, deterministic=True)[0], act)  # β = 0
        obs, *_ = env.step(act)
    assert not np.array_equal(labels, executed)  # the untrained learner is not the walker
    again = record_top_episode(TraverseEnv(**SMALL), 5, model)
    assert np.array_equal(np.stack(again.actions), labels)
    assert np.array_equal(np.stack(again.executed), executed)
    walker = record_top_episode(TraverseEnv(**SMALL), 5, model, beta=1.0)
    assert np.array_equal(np.stack(walker.executed), np.stack(walker.actions))
    assert walker.success


def test_a_dagger_round_aggregates_the_earlier_demonstrations(demos: Path, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]
                                                              ) -> None:
    from piratenav.rl.demos import load_demos

    path = tmp_path / "top.zip"
    _untrained_top(path)
    out = tmp_path / "round-1"
    args = ["demos", "traverse", "--episodes", "2", "--out", str(out), "--seed", "1",
            "--dagger-policy", str(path), "--aggregate", str(demos), "--json"]
    for k, v in SMALL.items():
        args += ["--set", f"env.{k}={v}"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["recorded"] == 3
    manifest, episodes = load_demos(out, "traverse")
    walker, _ = load_demos(demos, "traverse")
    assert [r["round"] for r in manifest["episodes"]] == [0, 1, 1]
    assert np.array_equal(episodes[0]["actions"], load_demos(demos, "traverse")[1][0]["actions"])
    assert "executed" in episodes[1] and "executed" not in episodes[0]
    rounds = manifest["dagger"]["rounds"]
    assert len(rounds) == 1 and rounds[0]["episodes"] == 2 and rounds[0]["beta"] == 0.0
    assert rounds[0]["decisions"] == sum(len(e["actions"]) for e in episodes[1:])
    assert manifest["dagger"]["walker"]["episodes"] == 1
    assert manifest["operator_success_rate"] == walker["operator_success_rate"]
    with pytest.raises(InputError, match="^--aggregate: .* other env options"):
        from piratenav.rl.demos import record_demos

        record_demos("traverse", 1, tmp_path / "r2", dagger_policy=path, aggregate=out)
    assert main(["demos", "clamp-drive", "--episodes", "1", "--out", str(tmp_path / "r3"),
                 "--dagger-policy", str(path)]) == 2
    assert capsys.readouterr().err.strip() == (
        "piratenav: error: --dagger-policy: DAgger labels with the rules walker (traverse) "
        "or the per-step scripted turn (enter-turn, back-turn, rotate), not clamp-drive")
