"""Carried weights and curricula (§4.3.4: each curriculum step retrains the previous step's model).

``train.init_from`` (``piratenav train AGENT --init-from RUN_OR_MODEL``) starts a new run from
another run's weights and reward normalisation: a run directory (its ``model.zip``, else its
newest checkpoint) or a ``model.zip`` (with the ``vecnormalize.pkl`` beside it, if any).

A curriculum is a list of steps, each with its env settings (``env.*`` overrides of the run's
config) and a promotion rule: the windowed success rate of the step's training episodes reaching
``success_rate`` promotes, ``timesteps`` caps the step (then it moves on anyway, marked not
promoted). :func:`run_curriculum` trains the steps one after the other in ``DIR/steps/NN-name``
(each an ordinary run directory, with its checkpoints and ``summary.json``), every step from the
previous one's weights, and writes ``DIR/model.zip`` and ``DIR/summary.json`` at the end. A step
is done when its ``summary.json`` exists; resuming re-enters the step a killed run was in from
its last checkpoint. Named curricula live in ``piratenav/rl/curricula/NAME.json``.
"""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError

from piratenav.errors import InputError
from piratenav.io import atomic_write_text
from piratenav.rl.config import RunConfig, make_config
from piratenav.validation import FrozenModel, first_problem

CURRICULA = Path(__file__).resolve().parent / "curricula"
CURRICULUM = "curriculum.json"
STEPS = "steps"
FLAG = "--init-from"


# ---- carried weights ---------------------------------------------------------------------------
def model_source(source: str | Path, field: str = FLAG) -> tuple[Path, Path | None]:
    """(model.zip, vecnormalize.pkl or None) of a run directory or a model file."""
    from piratenav.rl.train import latest_checkpoint

    path = Path(source)
    if path.is_dir():
        if (path / "model.zip").exists():
            model = path / "model.zip"
        else:
            found = latest_checkpoint(path)
            if found is None:
                raise InputError(field, f"{path} holds no model.zip and no checkpoint")
            model = found[0] / "model.zip"
    elif path.is_file():
        model = path
    else:
        raise InputError(field, f"no such run or model: {path}")
    norm = model.parent / "vecnormalize.pkl"
    return model, norm if norm.exists() else None


def _shape(space: Any) -> Any:
    from gymnasium import spaces

    if isinstance(space, spaces.Dict):
        return {k: tuple(s.shape) for k, s in space.spaces.items()}
    return tuple(space.shape)


def carry_weights(model: Any, venv: Any, source: str | Path, field: str = FLAG) -> None:
    """Load the policy weights (and reward normalisation) of ``source`` into ``model`` (and the
    VecNormalize of ``venv``, when both have one). A different observation or action space, or
    a policy of another shape, is an :class:`InputError` on ``field`` naming both."""
    from stable_baselines3.common.save_util import load_from_zip_file
    from stable_baselines3.common.vec_env import VecNormalize

    zip_path, norm_path = model_source(source, field)
    try:
        data, params, _ = load_from_zip_file(zip_path, device=model.device)
    except Exception as err:  # a corrupt or foreign file: one line
        raise InputError(field, f"{zip_path} is not an SB3 model ({type(err).__name__})") from None
    for what, mine in (("observation", model.observation_space), ("action", model.action_space)):
        theirs = (data or {}).get(f"{what}_space")
        if theirs is None or _shape(theirs) != _shape(mine):
            raise InputError(field, f"{zip_path} has {what} space {_shape(theirs) if theirs else '?'}"
                                    f", this run's is {_shape(mine)}")
    try:
        model.policy.load_state_dict(params["policy"])
    except (KeyError, RuntimeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise InputError(field, f"{zip_path}: another policy model ({first})") from None
    if norm_path is not None and isinstance(venv, VecNormalize):
        with open(norm_path, "rb") as fh:
            saved = pickle.load(fh)
        saved = vars(saved)  # an unpickled VecNormalize without its env answers no getattr
        venv.ret_rms = saved["ret_rms"]
        if saved.get("obs_rms") is not None:
            venv.obs_rms = saved["obs_rms"]


def warm_start(model: Any, venv: Any, config: RunConfig) -> dict[str, float] | None:
    """Before a new run's first update: carry ``train.init_from``'s weights, then clone
    ``train.demos`` (:func:`piratenav.rl.bc.pretrain`); the cloning's last-epoch losses, or
    None without demonstrations."""
    if config.train.init_from:
        carry_weights(model, venv, config.train.init_from)
    if config.train.demos:
        from piratenav.rl.bc import pretrain

        return pretrain(model, venv, config)
    return None


# ---- curricula ---------------------------------------------------------------------------------
class CurriculumStep(FrozenModel):
    """One step: env settings and its promotion rule."""

    name: str = Field(min_length=1, max_length=40, pattern=r"^[A-Za-z0-9_.-]+$")
    #: ``env.*`` overrides of this step (keys without the ``env.`` prefix).
    env: dict[str, Any] = Field(default_factory=dict)
    #: Promote once the success rate over ``window`` training episodes reaches this.
    success_rate: float = Field(default=0.8, gt=0.0, le=1.0)
    window: int = Field(default=100, ge=1, le=100_000)
    #: The step's step budget (it moves on when spent, promoted or not).
    timesteps: int = Field(ge=1, le=10**10)


class Curriculum(FrozenModel):
    """A curriculum file: the agent it is for (optional) and its steps."""

    agent: str | None = None
    description: str = ""
    steps: list[CurriculumStep] = Field(min_length=1, max_length=50)


def named_curricula() -> list[str]:
    """The names of the shipped curricula."""
    return sorted(p.stem for p in CURRICULA.glob("*.json"))


def load_curriculum(spec: str | Path, field: str = "--curriculum") -> Curriculum:
    """A curriculum from a JSON file or a shipped name; every problem is one :class:`InputError`
    on ``field`` naming the file and the key (``steps.1.timesteps``)."""
    path = Path(spec)
    if not path.is_file():
        named = CURRICULA / f"{spec}.json"
        if not named.is_file():
            raise InputError(field, f"no such file or named curriculum: {spec} (named: "
                                    f"{', '.join(named_curricula())})")
        path = named
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(field, f"cannot read {path}: {err}") from None
    except json.JSONDecodeError as err:
        raise InputError(field, f"{path}: not valid JSON ({err.msg}, line {err.lineno})") from None
    if not isinstance(data, dict):
        raise InputError(field, f"{path}: expected a JSON object with \"steps\"")
    try:
        curriculum = Curriculum(**data)
    except ValidationError as err:
        p = first_problem(err)
        raise InputError(field, f"{path}: {p.field or 'curriculum'}: {p.message}") from None
    names = [s.name for s in curriculum.steps]
    if len(set(names)) != len(names):
        raise InputError(field, f"{path}: steps: step names must differ, got {names}")
    return curriculum


def step_config(base: RunConfig, curriculum: Curriculum, index: int, init_from: str | None
                ) -> RunConfig:
    """The run config of step ``index``: ``base`` with the step's env settings, budget and
    promotion rule, started from ``init_from``."""
    step = curriculum.steps[index]
    overrides: dict[str, Any] = {f"env.{k}": v for k, v in step.env.items()}
    overrides.update({"train.timesteps": step.timesteps, "train.stop_success_rate": step.success_rate,
                      "train.success_window": step.window, "train.init_from": init_from})
    if index > 0:
        overrides["train.demos"] = None  # the demonstrations shape the first step only
    try:
        return make_config(base.agent, overrides, base=base)
    except InputError as err:
        raise InputError("--curriculum", f"steps.{index} ({step.name}): {err.field}: "
                                         f"{err.message}") from None


def step_dirs(run_dir: Path, curriculum: Curriculum) -> list[Path]:
    return [run_dir / STEPS / f"{i:02d}-{s.name}" for i, s in enumerate(curriculum.steps)]


def run_curriculum(config: RunConfig | None, curriculum: Curriculum | None, run_dir: str | Path,
                   resume: bool = False, progress: bool = True) -> dict[str, Any]:
    """Train every step of ``curriculum`` in turn (see the module doc); ``resume`` continues a
    curriculum run from its saved config and curriculum. Returns the run's ``summary.json``."""
    from piratenav.rl.train import CONFIG, latest_checkpoint, train

    run_dir = Path(run_dir)
    if resume:
        if not (run_dir / CURRICULUM).exists():
            raise InputError("--resume", f"{run_dir} is not a curriculum run (no {CURRICULUM})")
        curriculum = load_curriculum(run_dir / CURRICULUM, field="--resume")
        from piratenav.rl.config import load_config

        config = load_config(run_dir / CONFIG, field="--resume")
    else:
        if config is None or curriculum is None:
            raise InputError("--curriculum", "a config and a curriculum are needed")
        if curriculum.agent is not None and curriculum.agent != config.agent:
            raise InputError("--curriculum", f"is for {curriculum.agent}, not {config.agent}")
        if (run_dir / CURRICULUM).exists():
            raise InputError("--out", f"{run_dir} already holds a curriculum run; resume it with "
                                      f"--resume {run_dir} or choose another --out")
        for i in range(len(curriculum.steps)):  # every step's settings, before any training
            step_config(config, curriculum, i, None)
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(run_dir / CONFIG, config.to_json() + "\n")
        atomic_write_text(run_dir / CURRICULUM,
                          json.dumps(curriculum.model_dump(mode="json"), indent=1) + "\n")
    steps: list[dict[str, Any]] = []
    previous = config.train.init_from
    dirs = step_dirs(run_dir, curriculum)
    for i, (step, folder) in enumerate(zip(curriculum.steps, dirs)):
        if (folder / "summary.json").exists():
            summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        else:
            started = (folder / CONFIG).exists() and latest_checkpoint(folder) is not None
            if started:
                result = train(None, folder, resume=True, progress=progress)
            else:
                result = train(step_config(config, curriculum, i, previous), folder,
                               progress=progress)
            summary = result.summary
        steps.append({"step": step.name, "dir": str(folder.relative_to(run_dir)),
                      "promoted": bool(summary["stopped_early"]),
                      "timesteps": summary["timesteps"], "wall_time": summary["wall_time"],
                      "training": summary["training"]})
        previous = str(folder)
    last = dirs[-1]
    for name in ("model.zip", "vecnormalize.pkl"):
        if (last / name).exists():
            tmp = run_dir / f".{name}.tmp"
            shutil.copyfile(last / name, tmp)
            tmp.replace(run_dir / name)
    summary = {"agent": config.agent, "curriculum": [s.name for s in curriculum.steps],
               "timesteps": sum(int(s["timesteps"]) for s in steps),
               "wall_time": round(sum(float(s["wall_time"]) for s in steps), 1), "steps": steps}
    atomic_write_text(run_dir / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary
