"""piratenav.rl.export: ONNX policies agree with torch, eval --onnx runs without torch, bad input
is one line, a failed export leaves no file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from piratenav.cli import main
from piratenav.rl.config import make_config
from piratenav.tasks import task
from piratenav.rl.envs import eval_seed
from piratenav.rl.evaluate import evaluate, load_model, resolve_policy
from piratenav.rl.export import OnnxPolicy, export_onnx, load_obs_norm, normalize_obs

TOL = 1e-5
SHORT = {"max_episode_seconds": 2.0}


def _record(env: gym.Env[Any, Any], model: Any, steps: int, seed: int) -> list[dict[str, Any]]:
    """Observations of ``steps`` env steps driven by ``model``'s sampled actions."""
    obs, _ = env.reset(seed=seed)
    seen = [obs]
    for _ in range(steps - 1):
        obs, _, terminated, truncated, _ = env.step(model.predict(obs)[0])
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + 2)
        seen.append(obs)
    return seen


def _batch(observations: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    return {k: np.stack([o[k] for o in observations]) for k in observations[0]}


def _fresh_run(folder: Path, agent: str, model_name: str, obs_norm: bool) -> Path:
    """An untrained ``model_name`` policy (its first mean action pushed to 4) saved as a run
    (``config.json``, ``model.zip``) and, with ``obs_norm``, a ``vecnormalize.pkl`` with
    made-up state/goal statistics."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from piratenav.rl.policies import policy_spec
    from piratenav.rl.train import algorithm_class

    config = make_config(agent, {"policy.model": model_name, "env.max_episode_seconds": 2.0})
    env = gym.make(task(agent).env_id, **config.env)
    name, kwargs = policy_spec(config.policy)
    model = algorithm_class(config)(name, env, policy_kwargs=kwargs, seed=0, n_steps=16,
                                    batch_size=16, device="cpu")
    with torch.no_grad():  # one mean far outside [-1, 1]: the graph must clip it as SB3 does
        model.policy.action_net.bias[0] = 4.0
    folder.mkdir(parents=True)
    model.save(folder / "model.zip")
    (folder / "config.json").write_text(config.to_json(), encoding="utf-8")
    if obs_norm:
        venv = VecNormalize(DummyVecEnv([lambda: env]), norm_obs=True, norm_reward=False,
                            norm_obs_keys=["state", "goal"])
        rng = np.random.default_rng(5)
        for key in ("state", "goal"):
            rms = venv.obs_rms[key]
            rms.mean = rng.normal(size=rms.mean.shape)
            rms.var = rng.uniform(0.2, 3.0, size=rms.var.shape)
        venv.save(str(folder / "vecnormalize.pkl"))
    env.close()
    return folder


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("onnx") / "clamp-drive.onnx"
    info = export_onnx("clamp-drive", out)
    path, config = resolve_policy("clamp-drive", None)
    return {"onnx": out, "info": info, "model": load_model(path, config), "config": config}


def test_shipped_clamp_drive_agrees(shipped: dict[str, Any]) -> None:
    model = shipped["model"]
    env = gym.make(task("clamp-drive").env_id, **shipped["config"].env)
    seen = _record(env, model, 12, eval_seed(0, 0))
    env.close()
    runner = OnnxPolicy(shipped["onnx"])
    assert runner.agent == "clamp-drive" and runner.config == shipped["config"]
    assert [i.name for i in runner.session.get_inputs()] == ["image", "state"]
    assert [o.name for o in runner.session.get_outputs()] == ["action"]
    assert runner.inputs["image"].type == "tensor(uint8)"
    batch = _batch(seen)
    want, _ = model.predict(batch, deterministic=True)
    (got,) = runner.run(batch)
    assert got.shape == (12, 12) and np.abs(got - want).max() <= TOL
    assert np.all(np.abs(got) <= 1.0)
    for obs, row in zip(seen[:3], want):
        assert np.abs(runner.act(obs) - row).max() <= TOL


def test_goal_policy_with_obs_norm_agrees(tmp_path: Path) -> None:
    run = _fresh_run(tmp_path / "run", "enter-turn", "new-cnn", obs_norm=True)
    info = export_onnx("enter-turn", tmp_path / "et.onnx", policy=run)
    assert info["inputs"] == ["image", "state", "goal"] and info["obs_norm"]
    model = load_model(*resolve_policy("enter-turn", run))
    norm = load_obs_norm(run / "model.zip")
    env = gym.make(task("enter-turn").env_id, **SHORT)
    batch = _batch(_record(env, model, 8, eval_seed(1, 0)))
    env.close()
    (got,) = OnnxPolicy(tmp_path / "et.onnx").run(batch)
    want, _ = model.predict(normalize_obs(norm, batch), deterministic=True)
    assert np.abs(got - want).max() <= TOL and np.all(got[:, 0] == 1.0)
    unnormalised, _ = model.predict(batch, deterministic=True)
    assert np.abs(got - unnormalised).max() > 1e-3  # the statistics are in the graph


def test_a_state_mlp_policy_runs_without_an_image(tmp_path: Path) -> None:
    """A state MLP ignores the camera, so its graph has no image input; it still runs, and
    agrees with torch (the shipped turns are state MLPs)."""
    run = _fresh_run(tmp_path / "run", "back-turn", "state-mlp", obs_norm=False)
    export_onnx("back-turn", tmp_path / "bt.onnx", policy=run)
    runner = OnnxPolicy(tmp_path / "bt.onnx")
    assert "image" not in runner.inputs and "state" in runner.inputs
    model = load_model(*resolve_policy("back-turn", run))
    env = gym.make(task("back-turn").env_id, **SHORT)
    seen = _record(env, model, 6, eval_seed(1, 0))
    env.close()
    want, _ = model.predict(_batch(seen), deterministic=True)
    for obs, row in zip(seen, want):
        assert np.abs(runner.act(obs) - row).max() <= TOL


def test_recurrent_policy_carries_its_state(tmp_path: Path) -> None:
    run = _fresh_run(tmp_path / "run", "enter-turn", "lstm", obs_norm=False)
    info = export_onnx("enter-turn", tmp_path / "lstm.onnx", policy=run)
    assert info["recurrent"] and info["outputs"] == ["action", "lstm_h_out", "lstm_c_out"]
    model = load_model(*resolve_policy("enter-turn", run))
    runner = OnnxPolicy(tmp_path / "lstm.onnx")
    env = gym.make(task("enter-turn").env_id, **SHORT)
    seen = _record(env, model, 6, eval_seed(2, 0))
    env.close()
    state, start = None, np.ones((1,), dtype=bool)
    for obs in seen:
        want, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros((1,), dtype=bool)
        assert np.abs(runner.act(obs) - want).max() <= TOL
    # a batch of two envs, the second starting its episode: its state is zeroed in the graph
    batch = _batch(seen[-2:])
    h, c = (np.repeat(s, 2, axis=1) for s in state)
    flags = np.array([False, True])
    want, (want_h, _) = model.predict(batch, state=(h, c), episode_start=flags, deterministic=True)
    got, got_h, _ = runner.run({**batch, "lstm_h": h, "lstm_c": c,
                                "episode_start": flags.astype(np.float32)})
    assert np.abs(got - want).max() <= TOL and np.abs(got_h - want_h).max() <= TOL


def test_eval_onnx_matches_torch_without_torch(shipped: dict[str, Any],
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    torch_result = evaluate("clamp-drive", episodes=1, seed=4, deterministic=True,
                            env_overrides=SHORT)
    import torch

    def no_torch(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("torch was called on the ONNX action path")

    monkeypatch.setattr(torch.nn.Module, "__call__", no_torch)
    result = evaluate("clamp-drive", episodes=1, seed=4, env_overrides=SHORT,
                      onnx=shipped["onnx"])
    assert result["runtime"] == "onnxruntime" and result["deterministic"]
    assert set(result) - {"runtime"} == set(torch_result) and result["episodes"] == 1
    # float rounding (~1e-7 in an action) grows over an episode of contact dynamics, so the
    # figures agree closely but not bit for bit
    assert result["mean_reward"] == pytest.approx(torch_result["mean_reward"], rel=0.1, abs=5.0)


def test_cli_export_and_eval(tmp_path: Path, shipped: dict[str, Any],
                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "policy.onnx"
    assert main(["export", "clamp-drive", "--onnx", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["onnx"] == str(out)
    assert out.read_bytes() == Path(shipped["onnx"]).read_bytes()  # deterministic export
    assert main(["eval", "clamp-drive", "--onnx", str(out), "--episodes", "1",
                 "--set", "env.max_episode_seconds=2"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("clamp-drive: success ")


def test_failed_export_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import torch

    def half_write(model: Any, args: Any, f: str, **kwargs: Any) -> None:
        Path(f).write_bytes(b"half an onnx file")
        raise RuntimeError("exporter crashed")

    monkeypatch.setattr(torch.onnx, "export", half_write)
    with pytest.raises(RuntimeError):
        export_onnx("clamp-drive", tmp_path / "p.onnx")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [
    ["export", "walk", "--onnx", "p.onnx"],
    ["export", "clamp-drive", "--policy", "NOTMODEL", "--onnx", "OUT/p.onnx"],
    ["export", "clamp-drive", "--onnx", "OUT/missing/p.onnx"],
    ["export", "clamp-drive", "--onnx", "OUT"],
    ["eval", "rotate", "--onnx", "SHIPPED"],  # the clamp drive's graph for another task
    ["eval", "clamp-drive", "--onnx", "NOTMODEL"],
    ["eval", "clamp-drive", "--onnx", "OUT/none.onnx"],
    ["eval", "enter-turn", "--onnx", "SHIPPED"],
    ["eval", "clamp-drive", "--onnx", "SHIPPED", "--policy", "NOTMODEL"],
])
def test_bad_input_one_line(args: list[str], tmp_path: Path, shipped: dict[str, Any],
                            capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "model.zip").write_text("not a model", encoding="utf-8")
    subs = {"NOTMODEL": str(tmp_path / "model.zip"), "SHIPPED": str(shipped["onnx"])}
    args = [subs.get(a, a.replace("OUT", str(tmp_path / "out"))) for a in args]
    (tmp_path / "out").mkdir()
    if args[1] == "walk":  # refused by argparse
        with pytest.raises(SystemExit, match="^2$"):
            main(args)
    else:
        assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("piratenav") and "error: " in lines[0], lines
    assert list((tmp_path / "out").iterdir()) == []
