"""Population based training (piratenav.rl.tune) end to end: the CLI's error lines,
``tune-compare``, and real Ray runs on tiny budgets — a two-trial run with one perturbation and
one trial whose worker process kills itself (retried from its checkpoint), the clone's weights
against the donor's checkpoint, and a driver killed with SIGKILL and resumed. The search space
and the outputs have their own files (test_tune_space.py, test_tune_results.py)."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import pytest

from piratenav.cli import main
from piratenav.rl.config import load_config
from piratenav.rl.tune import TABLE_5_1, TuneSettings

#: Budgets for CI: 16-step iterations, 8-step episodes (0.4 s at control_dt 0.05), one epoch.
TINY = {"ppo.n_steps": 16, "ppo.batch_size": 16, "ppo.n_epochs": 1, "train.n_envs": 1,
        "env.max_episode_seconds": 0.4}


def test_cli_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    (tmp_path / "torn.json").write_text('{"agent": "clamp-drive", "ppo": {')
    (tmp_path / "other.json").write_text(load_config(
        str(Path(__file__).resolve().parents[2] / "results" / "tune_clamp_drive" /
            "best_config.json")).model_copy(update={"agent": "rotate"}).to_json())
    for argv in (["tune", "clamp-drive", "--population", "1"],
                 ["tune", "clamp-drive", "--seed", "-1"],
                 ["tune", "clamp-drive", "--set", "ppo.nope=1"],
                 ["tune", "clamp-drive", "--space", "ppo.gamma=0.5:2"],
                 ["tune", "clamp-drive", "--resume", "--out", str(tmp_path / "none")],
                 ["tune", "clamp-drive", "--resume", "--population", "4"],
                 ["tune-compare", "clamp-drive", "--tuned", str(tmp_path / "missing.json")],
                 ["tune-compare", "clamp-drive", "--tuned", str(tmp_path / "torn.json")],
                 ["tune-compare", "clamp-drive", "--tuned", str(tmp_path / "other.json")],
                 ["tune-compare", "clamp-drive", "--tuned", str(tmp_path / "other.json"),
                  "--seeds", "0"]):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = int(exc.code or 0)
        assert code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("piratenav") and "error: " in err and "\n" not in err, (argv, err)
    assert not (tmp_path / "none").exists()


def test_compare_table_6_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``tune-compare``: both configs trained on the same seeds, evaluated on fresh seeds."""
    from piratenav.rl.config import make_config

    tuned = make_config("clamp-drive", {**TINY, "ppo.learning_rate": 1e-3, "ppo.gamma": 0.9})
    path = tmp_path / "tuned.json"
    path.write_text(tuned.to_json())
    out = tmp_path / "cmp"
    argv = ["tune-compare", "clamp-drive", "--tuned", str(path), "--seeds", "2", "--timesteps",
            "32", "--eval-episodes", "2", "--out", str(out), "--json"]
    assert main(argv) == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line["seeds"] == [0, 1] and line["baseline"]["n"] == 2 and line["tuned"]["n"] == 2
    report = json.loads((out / "compare.json").read_text())
    assert report["hyperparameters"]["baseline"] == {
        "learning_rate": 5e-5, "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2,
        "ent_coef": 0.01, "sb3_gae_lambda": 0.95}
    assert report["hyperparameters"]["tuned"]["learning_rate"] == 1e-3
    for arm in ("baseline", "tuned"):
        for seed, run in enumerate(report["arms"][arm]["runs"]):
            cfg = load_config(str(Path(run["run"]) / "config.json"))
            assert cfg.train.seed == seed and cfg.train.timesteps == 32
            assert run["eval"]["episodes"] == 2 and run["eval"]["seed"] == 1000 + seed
    assert "paired by seed" in (out / "compare.md").read_text()
    # a second call reuses the finished runs; another budget in the same folder is refused
    assert main(argv) == 0
    capsys.readouterr()
    assert main([*argv[:7], "64", *argv[8:]]) == 2


def test_fault_hook_fires_once(tmp_path: Path) -> None:
    """The test hook behind the crash tests: only the named trial, only before the named
    iteration, only while its marker is absent (so the retry goes on)."""
    from piratenav.rl.tune import inject_fault

    marker = tmp_path / "crashed"
    fault = {"trial_index": 1, "iteration": 3, "marker": str(marker)}
    for index, iteration in ((0, 3), (1, 2), (1, 4)):
        inject_fault(fault, index, iteration, f"x_0000{index}")
    inject_fault(None, 1, 3, "x_00001")
    assert not marker.exists()
    with pytest.raises(RuntimeError, match="injected fault in trial x_00001 at iteration 3"):
        inject_fault(fault, 1, 3, "x_00001")
    assert marker.read_text() == "x_00001 3\n"
    inject_fault({**fault, "kind": "exit"}, 1, 3, "x_00001")  # the retry: no second death


# ----------------------------------------------------------------------------- real Ray runs

needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                               reason='needs ray: pip install "ray[tune]==2.61.0"')


class _Stop(Exception):
    pass


@needs_ray
def test_run_tune_hands_the_config_space_to_ray(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """``piratenav tune --config FILE --set tune.* --space ...``: the Tuner gets the config's
    space (edited), population and perturbation interval — checked on a stand-in Tuner, so Ray
    itself is never started."""
    from ray import tune as ray_tune

    import piratenav.rl.tune.run as run_mod
    from piratenav.rl.config import make_config

    seen: dict[str, Any] = {}

    class FakeTuner:
        def __init__(self, trainable: Any, param_space: dict[str, Any], tune_config: Any,
                     run_config: Any) -> None:
            seen.update(param_space=param_space, tune_config=tune_config)

        def fit(self) -> Any:
            raise _Stop

    monkeypatch.setattr(ray_tune, "Tuner", FakeTuner)
    monkeypatch.setattr(run_mod, "init_ray", lambda address, verbose: False)
    path = tmp_path / "agent.json"
    path.write_text(make_config("clamp-drive", {
        "tune.space": {"ppo.gamma": "0.8:0.95", "ppo.learning_rate": "1e-5,1e-4",
                       "ppo.ent_coef": "0.005:0.01"},
        "tune.population": 3, "tune.perturbation_interval": 4}).to_json())
    out = tmp_path / "out"
    with pytest.raises(_Stop):
        main(["tune", "clamp-drive", "--config", str(path), "--out", str(out), "--quiet",
              "--set", "tune.space.ppo.clip_range=0.15:0.2", "--space", "ppo.ent_coef=off"])
    space = seen["param_space"]
    assert sorted(k for k in space if k != "_tune") == [
        "ppo.clip_range", "ppo.gamma", "ppo.learning_rate"]
    assert (space["ppo.gamma"].lower, space["ppo.gamma"].upper) == (0.8, 0.95)
    assert (space["ppo.clip_range"].lower, space["ppo.clip_range"].upper) == (0.15, 0.2)
    assert list(space["ppo.learning_rate"].categories) == [1e-5, 1e-4]
    assert space["_tune"]["space"]["ppo.gamma"] == {"low": 0.8, "high": 0.95}
    assert space["_tune"]["perturbation_interval"] == 4
    assert space["_tune"]["config"]["tune"]["population"] == 3
    tc = seen["tune_config"]
    assert tc.num_samples == 3
    assert sorted(tc.scheduler._hyperparam_mutations) == [
        "ppo.clip_range", "ppo.gamma", "ppo.learning_rate"]
    assert tc.scheduler._perturbation_interval == 4
    saved = json.loads((out / "tune.json").read_text())
    assert saved["population"] == 3 and saved["perturbation_interval"] == 4
    assert saved["config"]["tune"]["space"]["ppo.gamma"] == {"low": 0.8, "high": 0.95}
    # --population on the command line wins over the config's
    seen.clear()
    with pytest.raises(_Stop):
        main(["tune", "clamp-drive", "--config", str(path), "--out", str(tmp_path / "o2"),
              "--quiet", "--population", "2"])
    assert seen["tune_config"].num_samples == 2


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


def _slowest_trial_iteration(out: Path, trials: int) -> int:
    """The iteration the slowest of ``trials`` trials has reported (0 until all have)."""
    from piratenav.rl.tune import read_history

    latest: dict[str, int] = {}
    for r in read_history(out):
        latest[r["trial_id"]] = max(latest.get(r["trial_id"], 0), int(r.get("iteration", 0)))
    return min(latest.values()) if len(latest) >= trials else 0


@needs_ray
@pytest.mark.timeout(900)
def test_killed_run_resumes(tmp_path: Path) -> None:
    """``piratenav tune`` killed with SIGKILL mid-run; ``--resume`` continues from the trials'
    checkpoints (no trial starts over) and finishes."""
    out = tmp_path / "tune"
    sets = [a for k, v in {**TINY, "ppo.n_steps": 48, "ppo.batch_size": 48}.items()
            for a in ("--set", f"{k}={v}")]
    cmd = [sys.executable, "-m", "piratenav.cli", "tune", "clamp-drive", "--population", "2",
           "--perturbation-interval", "2", "--iterations", "5", "--out", str(out), "--quiet",
           *sets]
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["TUNE_GLOBAL_CHECKPOINT_S"] = "1"
    log = open(tmp_path / "first.log", "wb")
    first = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                             start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        # every trial past its first checkpoint (iteration 2): on a loaded machine one trial can
        # lag far behind the other, and a trial killed before any checkpoint rightly starts over
        while _slowest_trial_iteration(out, trials=2) < 3:
            assert first.poll() is None, (tmp_path / "first.log").read_text()[-3000:]
            assert time.monotonic() < deadline, "the first run made no progress"
            time.sleep(0.2)
    finally:
        _kill_group(first)
        log.close()
    from piratenav.rl.tune import read_history

    at_kill = {r["trial_id"]: 0 for r in read_history(out)}
    for r in read_history(out):
        at_kill[r["trial_id"]] = max(at_kill[r["trial_id"]], int(r["iteration"]))
    assert not (out / "summary.json").exists()
    second = subprocess.run([sys.executable, "-m", "piratenav.cli", "tune", "clamp-drive",
                             "--resume", "--out", str(out), "--quiet"], env=env,
                            capture_output=True, text=True, timeout=400)
    assert second.returncode == 0, second.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["iterations_done"] == {"0": 5, "1": 5}
    rows = read_history(out)
    for tid in {r["trial_id"] for r in rows}:
        mine = [r for r in rows if r["trial_id"] == tid]
        fresh = [r for r in mine if r["iteration"] == 1 and not r["restored_from"]]
        assert len(fresh) == 1, f"trial {tid} started over"
        # a trial still running at the kill resumes from a checkpoint at a perturbation boundary
        if at_kill.get(tid, 0) < 5:
            assert max(r["restored_iteration"] for r in mine) >= 2


@pytest.fixture(scope="module")
def ray_local() -> Any:
    import ray

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             object_store_memory=128 * 1024**2)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def smoke(ray_local: Any, tmp_path_factory: pytest.TempPathFactory) -> Any:
    """Two trials, a perturbation at iteration 2 (the worse one clones the better), trial 1's
    worker process killing itself once before iteration 3 (retried from its last checkpoint),
    three iterations."""
    from piratenav.rl.tune import run_tune

    root = tmp_path_factory.mktemp("pbt")
    settings = TuneSettings(
        agent="clamp-drive", population=2, perturbation_interval=2, iterations=3,
        out=str(root / "out"), overrides=dict(TINY), resample_probability=0.0,
        fault={"trial_index": 1, "iteration": 3, "marker": str(root / "crashed"),
               "kind": "exit"},
        record_restores=str(root / "restores"))
    t0 = time.monotonic()
    outcome = run_tune(settings, verbose=False)
    return outcome, settings, root, time.monotonic() - t0


@needs_ray
def test_smoke_two_trials_one_perturbation(smoke: Any) -> None:
    outcome, settings, root, wall = smoke
    out = outcome.out
    assert outcome.summary["errors"] == [] and outcome.summary["complete"]
    assert outcome.summary["iterations_done"] == {"0": 3, "1": 3}
    events = json.loads((out / "perturbations.json").read_text())
    assert len(events) == 1 and events[0]["iteration"] == 2
    for name in ("progress.csv", "progress.json", "best.json", "summary.json"):
        assert (out / name).stat().st_size > 50
    assert (out / "pbt.png").stat().st_size > 10_000
    config = load_config(str(out / "best_config.json"))
    best = json.loads((out / "best.json").read_text())
    assert config.agent == "clamp-drive" and config.ppo.n_steps == 16
    # best_config holds the searched λ; SB3 gets min(λ, 1) from it, as the trial's SB3 did
    assert config.ppo.gae_lambda == best["searched"]["ppo.gae_lambda"]
    assert best["gae_lambda"] == {"configured": config.ppo.gae_lambda,
                                  "sb3": min(config.ppo.gae_lambda, 1.0)}
    assert best["applied"]["ppo.gae_lambda"] == best["gae_lambda"]["sb3"]
    assert config.ppo.learning_rate in TABLE_5_1["ppo.learning_rate"].choices
    # the crash: trial 1 failed once at iteration 3 and was retried from a checkpoint at 2
    assert (root / "crashed").exists()
    rows = [r for r in json.loads((out / "progress.json").read_text())["rows"]
            if r["trial_index"] == 1]
    assert [r["iteration"] for r in rows] == [1, 2, 3]
    assert rows[-1]["restored_iteration"] == 2
    print(f"smoke run: {wall:.1f} s")


@needs_ray
def test_killed_trial_retried_from_its_last_checkpoint(smoke: Any) -> None:
    """A trial whose worker process dies mid-run (``os._exit`` before iteration 3) is retried by
    Ray (``FailureConfig.max_failures``) from the checkpoint it last reported (iteration 2), not
    from scratch: the retry loads exactly those weights and finishes the run."""
    import torch

    from piratenav.rl.tune import read_history

    outcome, settings, root, _ = smoke
    tid, killed_at = (root / "crashed").read_text().split()
    assert killed_at == "3" and tid.endswith("_00001")
    mine = [r for r in read_history(outcome.out) if r["trial_id"] == tid]
    (last,) = [r for r in mine if r["iteration"] == 3]
    retry = [r for r in mine if r["session"] == last["session"]]
    assert [r["iteration"] for r in retry] == [3] and last["restored_iteration"] == 2
    assert len({r["session"] for r in mine}) >= 2
    record = json.loads((root / "restores" / f"{tid}-{last['session']}.json").read_text())
    assert record["iteration"] == 2 and record["sha"] == last["restored_sha"]
    exp = Path(outcome.experiment)
    (source_dir,) = exp.glob(f"*_{record['from']}_*")  # its own, or its donor's after a clone
    restored = torch.load(Path(str(root / "restores" / f"{tid}-{last['session']}.pt")),
                          weights_only=True)
    saved = _policy_tensors(_checkpoint_at(source_dir, 2))
    assert restored.keys() == saved.keys()
    assert all(torch.equal(restored[n], saved[n]) for n in saved)
    # Ray counted the death as a failure of that trial (and of no other)
    errors = {p.parent.name for p in exp.glob("*/error.txt")}
    assert len(errors) == 1 and tid in errors.pop()
    assert outcome.summary["errors"] == [] and outcome.summary["iterations_done"]["1"] == 3


def _policy_tensors(model_zip: Path) -> dict[str, Any]:
    import io

    import torch

    with zipfile.ZipFile(model_zip) as z:
        return torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)


def _checkpoint_at(trial_dir: Path, iteration: int) -> Path:
    for state in trial_dir.glob("checkpoint_*/checkpoints/ckpt-*/state.json"):
        if json.loads(state.read_text())["iteration"] == iteration:
            return state.parent / "model.zip"
    raise AssertionError(f"no checkpoint at iteration {iteration} in {trial_dir}")


@needs_ray
def test_clone_starts_from_donor_weights(smoke: Any) -> None:
    outcome, settings, root, _ = smoke
    event = json.loads((outcome.out / "perturbations.json").read_text())[0]
    exp = Path(outcome.experiment)
    (clone_dir,) = exp.glob(f"*_{event['trial']}_*")
    (donor_dir,) = exp.glob(f"*_{event['donor']}_*")
    records = [json.loads(p.read_text()) | {"pt": p.with_suffix(".pt")}
               for p in (root / "restores").glob(f"{event['trial']}-*.json")]
    restores = [r for r in records if r["from"] == event["donor"] and r["iteration"] == 2]
    assert restores, records
    import torch

    restored = torch.load(restores[0]["pt"], weights_only=True)
    donor = _policy_tensors(_checkpoint_at(donor_dir, 2))
    own_before = _policy_tensors(_checkpoint_at(clone_dir, 2))
    assert restored.keys() == donor.keys()
    for name in donor:
        assert torch.equal(restored[name], donor[name]), name
    assert any(not torch.equal(own_before[n], donor[n]) for n in donor if n.endswith("weight"))
    # and its hyperparameters are the donor's, perturbed: lr one step along Table 5.1's list,
    # the rest x0.8 or x1.2 (clipped into range); no resampling in this run
    old, new = event["old"], event["new"]
    rows = json.loads((outcome.out / "progress.json").read_text())["rows"]
    donor_hp = next(r for r in rows if r["trial"] == event["donor"] and r["iteration"] == 2)
    lrs = TABLE_5_1["ppo.learning_rate"].choices
    assert abs(lrs.index(new["ppo.learning_rate"]) - lrs.index(donor_hp["ppo.learning_rate"])) <= 1
    for key in ("ppo.gamma", "ppo.gae_lambda", "ppo.clip_range", "ppo.ent_coef"):
        p = TABLE_5_1[key]
        assert any(math.isclose(new[key], p.clip(donor_hp[key] * f)) for f in (0.8, 1.2)), key
    assert old != new
