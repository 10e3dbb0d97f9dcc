"""piratenav.rl.train's public helpers and ``piratenav train --config FILE``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from piratenav.cli import main
from piratenav.errors import InputError
from piratenav.rl.config import RunConfig, load_config, make_config
from piratenav.rl.train import algorithm_class, hyperparameters

ROOT = Path(__file__).resolve().parents[2]
#: PBT's output on this machine (results/tune_clamp_drive/README.md).
BEST_CONFIG = ROOT / "results" / "tune_clamp_drive" / "best_config.json"

#: A tiny clamp-drive config (as tests/rl/test_rl.py's): short segments and episodes, one
#: 64-step rollout per iteration, one epoch.
TINY = {"env.segment_length": [6, 6], "env.max_episode_seconds": 4.0, "ppo.n_steps": 64,
        "ppo.batch_size": 32, "ppo.n_epochs": 1, "train.n_envs": 1, "train.timesteps": 128,
        "train.checkpoint_every": 64}


def _write(path: Path, config: RunConfig) -> Path:
    path.write_text(config.to_json() + "\n", encoding="utf-8")
    return path


# ---- algorithm_class / hyperparameters ---------------------------------------------------------
def test_algorithm_class_and_hyperparameters() -> None:
    import inspect

    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO

    config = make_config("clamp-drive", {"ppo.learning_rate": 3e-4, "ppo.gamma": 0.9,
                                         "ppo.target_kl": 0.05})
    assert algorithm_class(config) is PPO
    assert algorithm_class(make_config("clamp-drive", {"policy.model": "new-cnn"})) is PPO
    assert algorithm_class(make_config("clamp-drive", {"policy.model": "lstm"})) is RecurrentPPO
    hp = hyperparameters(config)
    assert hp["learning_rate"] == 3e-4 and hp["gamma"] == 0.9 and hp["target_kl"] == 0.05
    assert hp["n_steps"] == config.ppo.n_steps and hp["gae_lambda"] == config.ppo.gae_lambda
    for algo in (PPO, RecurrentPPO):  # every key is a constructor argument of both
        assert set(hp) <= set(inspect.signature(algo.__init__).parameters)


# ---- train --config ----------------------------------------------------------------------------
def test_best_config_of_the_tuning_run_is_accepted() -> None:
    """results/tune_clamp_drive/best_config.json is what ``train --config`` starts from."""
    best = load_config(BEST_CONFIG, field="--config")
    assert best.agent == "clamp-drive"
    over = make_config(best.agent, {"train.seed": 4, "train.timesteps": 500,
                                    "ppo.gamma": 0.95}, base=best)
    assert over.ppo.learning_rate == best.ppo.learning_rate and over.ppo.gamma == 0.95
    assert over.train.seed == 4 and over.train.timesteps == 500
    assert over.ppo.n_steps == best.ppo.n_steps == 512 and over.train.n_envs == 1
    # hparams on top of a file reseeds the five Table 6.1 fields (as for a default config)
    assert make_config(best.agent, {"hparams": "previous"}, base=best).ppo.learning_rate == 5e-5


def test_train_from_config_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The agent comes from the file; --set, --seed, --envs and --timesteps apply on top."""
    file = _write(tmp_path / "best_config.json",
                  make_config("clamp-drive", {**TINY, "ppo.learning_rate": 1e-3,
                                              "ppo.clip_range": 0.15, "train.n_envs": 2}))
    out = tmp_path / "run"
    assert main(["train", "--config", str(file), "--timesteps", "64", "--seed", "3", "--envs",
                 "1", "--set", "ppo.gamma=0.9", "--out", str(out), "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["run"] == str(out) and summary["agent"] == "clamp-drive"
    assert summary["timesteps"] == 64
    saved = load_config(out / "config.json")
    assert saved.ppo.learning_rate == 1e-3 and saved.ppo.clip_range == 0.15  # from the file
    assert saved.ppo.gamma == 0.9 and saved.train.seed == 3 and saved.train.n_envs == 1
    assert saved.train.timesteps == 64 and saved.env["segment_length"] == [6, 6]
    assert (out / "model.zip").is_file()


def test_train_config_with_the_same_agent_given(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """An explicit AGENT equal to the file's is accepted (the next error is the bad --set)."""
    file = _write(tmp_path / "c.json", make_config("clamp-drive", TINY))
    assert main(["train", "clamp-drive", "--config", str(file), "--set", "ppo.nope=1",
                 "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("piratenav: error: ppo.nope:"), err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("case, field", [
    ("missing", "--config"), ("folder", "--config"), ("not-json", "--config"),
    ("not-object", "--config"), ("bad-value", "--config"), ("unknown-key", "--config"),
    ("bad-env-option", "--config"), ("other-agent", "agent"), ("with-resume", "--config"),
])
def test_train_config_bad_input_one_line(case: str, field: str, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    good = make_config("clamp-drive", TINY)
    data = json.loads(good.to_json())
    file = tmp_path / "c.json"
    extra: list[str] = []
    if case == "missing":
        file = tmp_path / "nope.json"
    elif case == "folder":
        file = tmp_path
    elif case == "not-json":
        file.write_text("{\"agent\": \"clamp-drive\",")
    elif case == "not-object":
        file.write_text("[1, 2]")
    elif case == "bad-value":
        data["ppo"]["gamma"] = 3
        file.write_text(json.dumps(data))
    elif case == "unknown-key":
        data["ppo"]["lr"] = 1e-4
        file.write_text(json.dumps(data))
    elif case == "bad-env-option":
        data["env"]["bogus"] = 1
        file.write_text(json.dumps(data))
    elif case == "other-agent":
        _write(file, good)
        extra = ["enter-turn"]
    elif case == "with-resume":
        _write(file, good)
        extra = ["--resume", str(tmp_path / "run")]
    out = tmp_path / "out"
    assert main(["train", *extra, "--config", str(file), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"piratenav: error: {field}: "), err
    if field == "--config" and case != "with-resume":
        assert str(file) in err
    assert not out.exists()


def test_load_config_names_the_field(tmp_path: Path) -> None:
    bad = tmp_path / "config.json"
    bad.write_text("{}")
    with pytest.raises(InputError) as err:
        load_config(bad)
    assert err.value.field == str(bad) and "agent" in err.value.message
    with pytest.raises(InputError) as err:
        load_config(bad, field="--tuned")
    assert err.value.field == "--tuned" and str(bad) in err.value.message


# ---- throughput: torch threads, channels-last convolutions, the training benchmark --------------
def test_thread_switch_sets_and_restores_torch_threads() -> None:
    import torch

    from piratenav.rl.train import thread_switch

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        switch = thread_switch(rollout=1, update=2)
        switch.on_rollout_end()  # the PPO update follows
        assert torch.get_num_threads() == 2
        switch.on_rollout_start()
        assert torch.get_num_threads() == 1
        switch.on_rollout_end()
        switch.on_training_end()
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def test_update_and_rollout_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    from piratenav.rl.train import rollout_threads, update_threads

    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert update_threads(make_config("clamp-drive")) == 2  # one per env worker
    assert update_threads(make_config("clamp-drive", {"train.n_envs": 1})) == 1
    assert update_threads(make_config("clamp-drive", {"train.n_envs": 8})) == 2  # at most the cores
    assert update_threads(make_config("clamp-drive", {"train.update_threads": 3})) == 3
    assert rollout_threads(make_config("clamp-drive")) == 1
    assert rollout_threads(make_config("clamp-drive", {"train.torch_threads": 0})) == 2


@pytest.mark.parametrize("model", ["old-cnn", "new-cnn"])
def test_convolutions_run_channels_last(model: str) -> None:
    """The extractor hands its convolutions an NHWC-strided image (oneDNN's faster kernels) and
    gives the features of the plain NCHW computation."""
    import gymnasium as gym
    import torch

    from piratenav.rl.policies import NewCNN, OldCNN

    space = gym.spaces.Dict({"image": gym.spaces.Box(0, 255, (3, 64, 64), np.uint8),
                             "state": gym.spaces.Box(-1.0, 1.0, (5,), np.float32)})
    torch.manual_seed(0)
    extractor = (OldCNN if model == "old-cnn" else NewCNN)(space)
    seen: list[bool] = []
    extractor.cnn[0].register_forward_pre_hook(
        lambda _m, args: seen.append(args[0].is_contiguous(memory_format=torch.channels_last)))
    obs = {"image": torch.rand(4, 3, 64, 64), "state": torch.rand(4, 5)}
    with torch.no_grad():
        out = extractor(obs)
        flat = extractor.cnn[4](extractor.cnn[3](extractor.cnn[2](extractor.cnn[1](
            torch.nn.functional.conv2d(obs["image"], extractor.cnn[0].weight,
                                       extractor.cnn[0].bias, stride=2)))))
    assert seen == [True]
    if extractor.hidden is None:
        torch.testing.assert_close(out[:, :flat.shape[1]], flat)


def test_bench_train_prints_the_keys(tmp_path: Path) -> None:
    import subprocess
    import sys

    flags = [f"--set={k}={json.dumps(v) if isinstance(v, list) else v}" for k, v in TINY.items()
             if k not in ("train.n_envs", "train.timesteps")]
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_train.py"),
                          "--timesteps", "128", "--envs", "1", "--env-steps", "10", *flags],
                         capture_output=True, text=True, timeout=600, check=True, cwd=tmp_path)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["timesteps"] == 128 and result["envs"] == 1
    assert result["env_steps_per_s"] > 0 and result["train_steps_per_s"] > 0
    assert result["ratio"] == pytest.approx(result["train_steps_per_s"] / result["env_steps_per_s"],
                                            rel=0.01)
    assert len(result["rollout_s"]) == len(result["update_s"]) == 2  # two 64-step iterations


@pytest.mark.parametrize("model", ["old-cnn", "new-cnn"])
def test_bfloat16_convolutions_give_float32_features_close_to_float32(model: str) -> None:
    """``policy.cnn_precision=bfloat16`` runs the convolutions in bfloat16 and hands the rest of
    the model float32 features within bfloat16's rounding of the float32 ones."""
    import gymnasium as gym
    import torch

    from piratenav.rl.policies import NewCNN, OldCNN

    space = gym.spaces.Dict({"image": gym.spaces.Box(0, 255, (3, 64, 64), np.uint8),
                             "state": gym.spaces.Box(-1.0, 1.0, (5,), np.float32)})
    cls = OldCNN if model == "old-cnn" else NewCNN
    torch.manual_seed(0)
    exact = cls(space)
    fast = cls(space, precision="bfloat16")
    fast.load_state_dict(exact.state_dict())
    seen: list[torch.dtype] = []
    fast.cnn[2].register_forward_hook(lambda _m, _a, out: seen.append(out.dtype))
    obs = {"image": torch.rand(4, 3, 64, 64), "state": torch.rand(4, 5)}
    with torch.no_grad():
        a, b = exact(obs), fast(obs)
    assert seen == [torch.bfloat16] and b.dtype == torch.float32
    torch.testing.assert_close(b, a, atol=0.05, rtol=0.02)
    assert not torch.equal(a, b)


def test_policies_use_fused_adam_with_ppo_eps() -> None:
    from piratenav.rl.config import PolicyConfig
    from piratenav.rl.policies import policy_spec

    for model in ("old-cnn", "new-cnn", "lstm", "state-mlp"):
        _, kwargs = policy_spec(PolicyConfig(model=model))
        assert kwargs["optimizer_kwargs"] == {"eps": 1e-5, "fused": True}
    _, kwargs = policy_spec(PolicyConfig(model="new-cnn", cnn_precision="bfloat16"))
    assert kwargs["features_extractor_kwargs"]["precision"] == "bfloat16"


def test_state_mlp_hidden_layers_are_configurable() -> None:
    from piratenav.rl.config import PolicyConfig
    from piratenav.rl.policies import policy_spec

    _, kwargs = policy_spec(PolicyConfig(model="state-mlp"))
    assert kwargs["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}
    _, kwargs = policy_spec(PolicyConfig(model="state-mlp", mlp_hidden=(256, 128, 32)))
    assert kwargs["net_arch"] == {"pi": [256, 128, 32], "vf": [256, 128, 32]}
    with pytest.raises(InputError, match="policy.mlp_hidden"):
        make_config("enter-turn", {"policy.mlp_hidden": []})


def test_training_vec_env_steps_its_last_env_in_process_like_subprocesses() -> None:
    """With two envs, the last steps in this process: the same observations, rewards, dones and
    infos as SB3's SubprocVecEnv of the same envs, episode ends and resets included."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from piratenav.rl.envs import _EnvFactory, _InProcessRemote, _TrainSeeds, make_train_vec_env

    config = make_config("clamp-drive", {k: v for k, v in TINY.items() if k.startswith("env.")})
    mixed = make_train_vec_env(config.env_id, config.env, 2, 3, 0)
    plain = SubprocVecEnv([_EnvFactory(config.env_id, config.env, _TrainSeeds(3, 0, i))
                           for i in range(2)], start_method="fork")
    try:
        assert isinstance(mixed.remotes[-1], _InProcessRemote) and len(mixed.processes) == 1
        assert mixed.num_envs == 2 and mixed.observation_space == plain.observation_space
        for venv in (mixed, plain):
            venv.action_space.seed(0)
        a, b = mixed.reset(), plain.reset()
        rng = np.random.default_rng(0)
        dones = 0
        for _ in range(150):
            actions = rng.uniform(-1, 1, (2, *mixed.action_space.shape)).astype(np.float32)
            (oa, ra, da, ia), (ob, rb, db, ib) = mixed.step(actions), plain.step(actions)
            for key in oa:
                np.testing.assert_array_equal(oa[key], ob[key])
            np.testing.assert_array_equal(ra, rb)
            np.testing.assert_array_equal(da, db)
            assert [i["episode_seed"] for i in ia] == [i["episode_seed"] for i in ib]
            dones += int(da.sum())
        assert dones >= 2  # episodes ended, and the in-process env reset like a worker
        assert mixed.get_attr("spec")[1].id == config.env_id
        assert mixed.env_method("get_wrapper_attr", "spec", indices=[1])[0].id == config.env_id
        assert mixed.env_is_wrapped(Monitor) == [True, True]
    finally:
        mixed.close()
        plain.close()
    assert mixed.closed


def test_bench_train_breakdown(tmp_path: Path) -> None:
    import subprocess
    import sys

    flags = [f"--set={k}={json.dumps(v) if isinstance(v, list) else v}" for k, v in TINY.items()
             if k not in ("train.n_envs", "train.timesteps")]
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_train.py"),
                          "--timesteps", "256", "--envs", "2", "--env-steps", "10", "--profile",
                          *flags], capture_output=True, text=True, timeout=600, check=True,
                         cwd=tmp_path)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    parts = result["breakdown"]
    assert {"in_process_env_steps", "wait_and_transfer", "inference", "update_backward",
            "update_other", "rollout_other"} <= set(parts)
    assert parts["in_process_env_steps"]["s"] > 0 and parts["update_backward"]["s"] > 0
    assert sum(p["share"] for p in parts.values()) == pytest.approx(1.0, abs=0.02)


def test_bench_precision_compares_the_two_updates(tmp_path: Path) -> None:
    import subprocess
    import sys

    flags = [f"--set={k}={json.dumps(v) if isinstance(v, list) else v}" for k, v in TINY.items()
             if k not in ("train.n_envs", "train.timesteps")]
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_precision.py"),
                          "--agent", "clamp-drive", "--model", "new-cnn", "--set=train.n_envs=2",
                          *flags], capture_output=True, text=True, timeout=600, check=True,
                         cwd=tmp_path)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["steps"] == 128 and result["model"] == "new-cnn"
    assert 0.9 < result["grad_cosine"] < 1.0  # close, and not the same computation
    assert result["kl_update"] > 0 and result["update_s"]["bfloat16"] > 0


def test_lstm_sequences_in_one_call_match_sb3_contribs_step_loop() -> None:
    """:func:`process_sequence` gives sb3-contrib's outputs and final states: in one LSTM call
    where episodes start only at sequences' first steps, through sb3-contrib's loop otherwise."""
    import torch
    from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

    from piratenav.rl.policies import PirateLstmPolicy, process_sequence

    assert PirateLstmPolicy._process_sequence is process_sequence
    torch.manual_seed(0)
    lstm = torch.nn.LSTM(6, 5)
    n_seq, length = 4, 7
    features = torch.randn(n_seq * length, 6)
    states = (torch.randn(1, n_seq, 5), torch.randn(1, n_seq, 5))
    first_only = torch.zeros(n_seq, length)
    first_only[[0, 2], 0] = 1.0
    middle = first_only.clone()
    middle[1, 3] = 1.0
    for starts in (first_only, middle, torch.zeros(n_seq, length)):
        with torch.no_grad():
            ours, (h, c) = process_sequence(features, states, starts.flatten(), lstm)
            ref, (rh, rc) = RecurrentActorCriticPolicy._process_sequence(features, states,
                                                                         starts.flatten(), lstm)
        torch.testing.assert_close(ours, ref)
        torch.testing.assert_close(h, rh)
        torch.testing.assert_close(c, rc)


def test_bench_vec_env_prints_both_layouts(tmp_path: Path) -> None:
    import subprocess
    import sys

    flags = [f"--set={k}={json.dumps(v)}" for k, v in TINY.items() if k.startswith("env.")]
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_vec_env.py"),
                          "--steps", "5", "--warmup", "2", *flags], capture_output=True,
                         text=True, timeout=600, check=True, cwd=tmp_path)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["envs"] == 2 and result["subprocesses"] > 0 and result["in_process_last"] > 0
