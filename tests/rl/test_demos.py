"""``piratenav demos``: the operator's successful episodes in the task's own spaces."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from piratenav.cli import main
from piratenav.envs.actions import drive_action_map, rotate_action_map
from piratenav.rl.demos import MANIFEST, demo_seed, load_demos, operator_action, record_demos
from piratenav.rl.envs import eval_seed, is_eval_seed
from piratenav.robot import names as N

#: Short clamp-drive episodes the operator finishes (about 5 s of driving).
DEMO_ENV = {"segment_length": [6, 6], "max_episode_seconds": 8.0}


def test_demos_writes_successful_episodes_with_a_manifest(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    out = tmp_path / "demos"
    assert main(["demos", "clamp-drive", "--episodes", "2", "--out", str(out), "--seed", "3",
                 "--set", "env.segment_length=[6,6]", "--set", "env.max_episode_seconds=8",
                 "--json"]) == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert last["recorded"] == 2
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["agent"] == "clamp-drive" and manifest["env"] == DEMO_ENV
    assert manifest["env_config"]["max_episode_seconds"] == 8.0
    rows = manifest["episodes"]
    assert [r["file"] for r in rows] == ["episode-0000.npz", "episode-0001.npz"]
    assert all(r["seed"] == demo_seed(3, k) for k, r in enumerate(rows))  # every try succeeded
    assert not any(is_eval_seed(r["seed"]) for r in rows)
    assert manifest["replay_success_rate"] == np.mean([r["replay_success"] for r in rows])
    env = gym.make("piratenav/ClampDrive-v0", **DEMO_ENV)
    _, episodes = load_demos(out, "clamp-drive")
    for row, ep in zip(rows, episodes):
        assert ep["actions"].shape == (row["steps"], 12) and ep["rewards"].shape == (row["steps"],)
        assert np.all(np.abs(ep["actions"]) <= 1.0)
        for key, space in env.observation_space.spaces.items():
            assert ep[f"obs_{key}"].shape == (row["steps"], *space.shape)
            assert ep[f"obs_{key}"].dtype == space.dtype
        # previous_action in the state is the derived action of the step before
        state = ep["obs_state"]
        np.testing.assert_allclose(state[1:, 27:39], ep["actions"][:-1], atol=1e-6)
        assert not state[0, 27:39].any()
        assert ep["rewards"].sum() == pytest.approx(row["return"], abs=1e-2)
    env.close()
    # the same call again is refused rather than mixed in
    assert main(["demos", "clamp-drive", "--episodes", "1", "--out", str(out)]) == 2
    assert "already holds demonstrations" in capsys.readouterr().err


def test_demos_recorded_episodes_replay(tmp_path: Path) -> None:
    manifest = record_demos("clamp-drive", 1, tmp_path, seed=0, env_overrides=DEMO_ENV)
    assert manifest["episodes"][0]["replay_success"]  # the straight drive is expressible
    assert manifest["replay_success_rate"] == 1.0


def test_noisy_demos_execute_noise_and_label_the_operators_own_action(tmp_path: Path) -> None:
    """DART: the robot executes the operator's action plus noise on about half the steps; the
    labels stay the operator's, the observation's previous action is the executed one, and the
    same seed records the same folder."""
    from piratenav.control import ScriptedConfig

    clean = record_demos("clamp-drive", 1, tmp_path / "clean", seed=0, env_overrides=DEMO_ENV)
    noisy = [record_demos("clamp-drive", 1, tmp_path / name, seed=0, env_overrides=DEMO_ENV,
                          noise=0.2, noise_fraction=0.5) for name in ("noisy", "again")]
    assert noisy[0]["noise"] == {"std": 0.2, "fraction": 0.5} and "executed" not in clean
    assert clean["noise"]["std"] == 0.0
    (c,), (n,), (m,) = (load_demos(tmp_path / name, "clamp-drive")[1]
                        for name in ("clean", "noisy", "again"))
    assert "executed" not in c and sorted(n) == sorted(m)
    assert all(np.array_equal(n[k], m[k]) for k in n)  # deterministic per seed
    noise = n["executed"] - n["actions"]
    perturbed = np.any(noise != 0.0, axis=1)
    assert 0.3 < perturbed.mean() < 0.7
    assert 0.1 < float(np.std(noise[perturbed])) < 0.25
    # previous_action (state 27:39) is what the robot executed
    np.testing.assert_allclose(n["obs_state"][1:, 27:39], n["executed"][:-1], atol=1e-6)
    # the robot went elsewhere, yet while the operator only settles its servo targets are
    # time-scheduled: the labels there are the clean run's, the executed setpoints are not
    assert not np.array_equal(n["obs_state"][:20], c["obs_state"][:20])
    setpoints = [k for k, name in enumerate(drive_action_map("12").layout)
                 if name.endswith("_setpoint")]
    settle = int(round(ScriptedConfig().settle_time / 0.05))
    np.testing.assert_array_equal(n["actions"][:settle, setpoints],
                                  c["actions"][:settle, setpoints])
    assert perturbed[:settle].any()
    assert not np.array_equal(n["executed"][:settle, setpoints], c["actions"][:settle, setpoints])


def test_demos_noise_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from piratenav.errors import InputError

    assert main(["demos", "clamp-drive", "--episodes", "1", "--out", str(tmp_path / "a"),
                 "--noise", "-0.1"]) == 2
    assert "--noise" in capsys.readouterr().err
    with pytest.raises(InputError, match="--noise-fraction"):
        record_demos("clamp-drive", 1, tmp_path / "b", noise=0.1, noise_fraction=0.0)
    with pytest.raises(InputError, match="discrete"):
        record_demos("traverse", 1, tmp_path / "c", noise=0.1)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


class _World:
    """Just what :func:`operator_action` reads: robot limits, ctrl, clamp modes, joints."""

    def __init__(self, ctrl: np.ndarray, mode: str = "velocity") -> None:
        from piratenav.robot.model import RobotConfig

        self.robot = RobotConfig()
        self.data = type("D", (), {"ctrl": ctrl, "qpos": np.zeros(6)})()
        self.joint_qpos = np.arange(6)
        self.mode = mode

    def clamp_mode(self, joint: str) -> str:
        return self.mode


@pytest.mark.parametrize("variant", ["9", "9-backward", "10", "12", "12-signed"])
def test_operator_action_inverts_the_action_map(variant: str) -> None:
    """Where the map can express the operator's ctrl, map(operator_action(ctrl)) == ctrl."""
    rng = np.random.default_rng(0)
    amap = drive_action_map(variant)
    action = rng.uniform(-1, 1, amap.size).astype(np.float32)
    world = _World(np.zeros(14))
    world.data.ctrl = amap.ctrl(action, world)  # type: ignore[arg-type]
    back = operator_action(amap, world, 0.05)
    np.testing.assert_allclose(amap.ctrl(back, world), world.data.ctrl, atol=1e-5)  # type: ignore[arg-type]


def test_operator_action_clips_what_the_map_cannot_express() -> None:
    amap = rotate_action_map("5+1")
    ctrl = np.zeros(14)
    ctrl[N.SERVO_CTRL] = 10.0  # beyond every joint's range
    world = _World(ctrl, mode="position")
    a = operator_action(amap, world, 0.05)
    assert a.shape == (6,) and np.all(a == 1.0)
    ctrl[N.SERVO_CTRL] = -10.0  # a V the operator opens: the velocity clamp can only stop
    assert np.all(operator_action(amap, world, 0.05) == -1.0)


def test_load_demos_errors(tmp_path: Path) -> None:
    from piratenav.errors import InputError

    with pytest.raises(InputError, match="holds no manifest.json"):
        load_demos(tmp_path, "clamp-drive")
    (tmp_path / MANIFEST).write_text(json.dumps({"agent": "rotate", "episodes": []}))
    with pytest.raises(InputError, match="holds rotate demonstrations"):
        load_demos(tmp_path, "clamp-drive")
    assert eval_seed(0, 0) != demo_seed(0, 0)


def test_operator_demos_in_the_rotate_moves_space_are_refused(tmp_path: Path, capsys) -> None:
    """The operator's roll runs its own timeline, not the nine moves: only the per-step expert
    can label ``moves``; the refusal is one line and writes nothing."""
    out = tmp_path / "demos"
    assert main(["demos", "rotate", "--episodes", "1", "--out", str(out),
                 "--set", "env.action_space=moves"]) == 2
    err = capsys.readouterr().err
    assert "--expert" in err and "moves" in err and "Traceback" not in err
    assert not out.exists()


def test_an_aggregate_recorded_before_a_new_env_option_still_matches() -> None:
    """A recording made before an env option existed matches a config that leaves the new
    option at its default, and no other: a recorded value that differs, or the new option set
    otherwise, is another env."""
    from piratenav.rl.config import env_config_dict, make_config
    from piratenav.rl.demos import same_env_config

    config = make_config("back-turn", {"env.randomize": True})
    recorded = json.loads(json.dumps(env_config_dict(config)))
    assert same_env_config(recorded, config)
    older = {k: v for k, v in recorded.items() if k != "start"}
    assert same_env_config(older, config)
    assert not same_env_config(older, make_config("back-turn", {"env.start": "entered"}))
    assert not same_env_config({**recorded, "randomize": False}, config)
    assert not same_env_config({**recorded, "no_such_option": 1}, config)
