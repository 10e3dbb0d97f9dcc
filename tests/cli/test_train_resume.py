"""``piratenav train AGENT --resume DIR``: a matching agent is accepted, another is one line."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

import piratenav.rl.train as train_module
from piratenav.cli import main
from piratenav.rl.config import make_config


@pytest.fixture
def run_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, list[dict[str, Any]]]:
    run = tmp_path / "run"
    run.mkdir()
    (run / train_module.CONFIG).write_text(make_config("clamp-drive", {}).to_json() + "\n")
    calls: list[dict[str, Any]] = []

    def fake_train(config: Any, out: Any, **kwargs: Any) -> Any:
        calls.append({"config": config, "out": out, **kwargs})
        return SimpleNamespace(run_dir=out, summary={})

    monkeypatch.setattr(train_module, "train", fake_train)
    return run, calls


@pytest.mark.parametrize("agent", ["clamp-drive", "clamp_drive"])
def test_resume_with_the_runs_agent(agent: str, run_dir: tuple[Path, list[dict[str, Any]]],
                                    capsys: pytest.CaptureFixture[str]) -> None:
    run, calls = run_dir
    assert main(["train", agent, "--resume", str(run), "--timesteps", "64", "--no-progress"]) == 0
    assert calls == [{"config": None, "out": run, "resume": True, "timesteps": 64,
                      "progress": False}]
    assert capsys.readouterr().err == ""


def test_resume_with_another_agent_is_one_line(run_dir: tuple[Path, list[dict[str, Any]]],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    run, calls = run_dir
    assert main(["train", "rotate", "--resume", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("piratenav: error: agent: rotate differs")
    assert "clamp-drive" in err[0] and str(run) in err[0]
    assert calls == []


def test_resume_still_refuses_other_options(run_dir: tuple[Path, list[dict[str, Any]]],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    run, calls = run_dir
    assert main(["train", "clamp-drive", "--resume", str(run), "--seed", "3"]) == 2
    assert capsys.readouterr().err.startswith("piratenav: error: --resume: ")
    assert calls == []
