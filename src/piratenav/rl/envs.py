"""Environments for training and evaluation, with disjoint episode-seed spaces.

Every episode, in training and in evaluation, is reset with its own integer seed, drawn from
one of two spaces that cannot meet by construction:

* training:   ``2 · (stream · 2³² + k)``      (even), ``stream`` = (run seed, resume, env index)
* evaluation: ``2 · (seed · 2³² + k) + 1``    (odd)

with ``k`` the episode's number in its stream. A network, start pose and rollout are a pure
function of the env's seed (the envs' determinism contract), so no evaluation episode repeats a
training one.
"""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym

import piratenav  # noqa: F401  (registers the env ids)

_K_BITS = 32
MAX_ENVS = 64
MAX_RESUMES = 4096

#: The keys of the final ``info`` kept per episode (where the task has them).
EPISODE_KEYS = ("success", "wrong_target", "distance", "exploration", "failure", "reducer",
                "wide", "start", "configuration", "episode_seed")


def train_seed(run_seed: int, resume: int, env_index: int, k: int) -> int:
    """Seed of training episode ``k`` of env ``env_index`` in the ``resume``-th session."""
    if not (0 <= env_index < MAX_ENVS and 0 <= resume < MAX_RESUMES and k >= 0 and run_seed >= 0):
        raise ValueError("seed indices out of range")
    stream = (run_seed * MAX_RESUMES + resume) * MAX_ENVS + env_index
    return 2 * ((stream << _K_BITS) | (k & ((1 << _K_BITS) - 1)))


def eval_seed(seed: int, k: int) -> int:
    """Seed of evaluation episode ``k`` for evaluation seed ``seed``."""
    if seed < 0 or not 0 <= k < (1 << _K_BITS):
        raise ValueError("seed indices out of range")
    return 2 * ((seed << _K_BITS) | k) + 1


def is_eval_seed(value: int) -> bool:
    return value % 2 == 1


def start_direction(env: gym.Env[Any, Any]) -> str:
    """``horizontal``, ``up`` or ``down``: the direction of travel out of the start port."""
    from piratenav.envs.scenarios import start_direction as of_network

    return of_network(env.unwrapped.network)  # type: ignore[attr-defined]


class SeededEpisodes(gym.Wrapper[Any, Any, Any, Any]):
    """Resets every episode with the next seed of ``seeds`` (ignoring the seed it is given) and
    adds ``episode_seed`` and ``start`` to every ``info``."""

    def __init__(self, env: gym.Env[Any, Any], seeds: Callable[[int], int], first: int = 0) -> None:
        super().__init__(env)
        self._seeds = seeds
        self.episodes = first
        self._seed = -1
        self._start = ""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        self._seed = self._seeds(self.episodes)
        self.episodes += 1
        obs, info = self.env.reset(seed=self._seed, options=options)
        self._start = start_direction(self.env)
        return obs, self._tag(info)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(reward), terminated, truncated, self._tag(info)

    def _tag(self, info: dict[str, Any]) -> dict[str, Any]:
        info["episode_seed"] = self._seed
        info["start"] = self._start
        return info


def make_env(env_id: str, env_kwargs: dict[str, Any], seeds: Callable[[int], int]
             ) -> gym.Env[Any, Any]:
    """One env: ``gym.make`` + :class:`SeededEpisodes` + SB3's ``Monitor`` (episode stats)."""
    from stable_baselines3.common.monitor import Monitor

    env = gym.make(env_id, **env_kwargs)
    return Monitor(SeededEpisodes(env, seeds))


class _TrainSeeds:
    """Picklable seed stream for a subprocess env."""

    def __init__(self, run_seed: int, resume: int, env_index: int) -> None:
        self.args = (run_seed, resume, env_index)

    def __call__(self, k: int) -> int:
        return train_seed(*self.args, k)


class _EnvFactory:
    def __init__(self, env_id: str, env_kwargs: dict[str, Any], seeds: Callable[[int], int]) -> None:
        self.env_id, self.env_kwargs, self.seeds = env_id, dict(env_kwargs), seeds

    def __call__(self) -> gym.Env[Any, Any]:
        return make_env(self.env_id, self.env_kwargs, self.seeds)


class _InProcessRemote:
    """Stands in for a worker's end of a pipe, served by an env in *this* process: each command
    :class:`~stable_baselines3.common.vec_env.SubprocVecEnv` sends runs when it is sent, and
    ``recv`` returns its answer (the protocol of SB3's ``_worker``)."""

    def __init__(self, env_fn: Callable[[], gym.Env[Any, Any]]) -> None:
        from stable_baselines3.common.vec_env.patch_gym import _patch_env

        self.env = _patch_env(env_fn())
        self._reset_info: dict[str, Any] = {}
        self._answer: Any = None

    def send(self, message: tuple[str, Any]) -> None:
        from stable_baselines3.common.env_util import is_wrapped

        command, data = message
        env = self.env
        if command == "step":
            obs, reward, terminated, truncated, info = env.step(data)
            done = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if done:
                info["terminal_observation"] = obs
                obs, self._reset_info = env.reset()
            self._answer = (obs, reward, done, info, self._reset_info)
        elif command == "reset":
            obs, self._reset_info = env.reset(seed=data[0], **({"options": data[1]} if data[1] else {}))
            self._answer = (obs, self._reset_info)
        elif command == "close":
            env.close()
        elif command == "get_spaces":
            self._answer = (env.observation_space, env.action_space)
        elif command == "env_method":
            self._answer = env.get_wrapper_attr(data[0])(*data[1], **data[2])
        elif command == "get_attr":
            self._answer = env.get_wrapper_attr(data)
        elif command == "has_attr":
            try:
                env.get_wrapper_attr(data)
                self._answer = True
            except AttributeError:
                self._answer = False
        elif command == "set_attr":
            self._answer = setattr(env, data[0], data[1])  # type: ignore[func-returns-value]
        elif command == "is_wrapped":
            self._answer = is_wrapped(env, data)
        elif command == "render":
            self._answer = env.render()
        else:
            raise NotImplementedError(f"`{command}` is not implemented in the in-process env")

    def recv(self) -> Any:
        return self._answer

    def close(self) -> None:
        pass


def _in_process_last_vec_env(env_fns: list[Callable[[], gym.Env[Any, Any]]],
                             start_method: str) -> Any:
    """A ``SubprocVecEnv`` whose last env steps in this process, after the others were sent their
    actions: the learner's core works instead of sleeping in ``recv``, and two cores run two
    processes rather than three (each wake-up of a sleeping process costs ~0.3 ms here)."""
    from stable_baselines3.common.vec_env import SubprocVecEnv
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class InProcessLastVecEnv(SubprocVecEnv):
        def __init__(self) -> None:
            super().__init__(env_fns[:-1], start_method=start_method)
            self.remotes = (*self.remotes, _InProcessRemote(env_fns[-1]))
            VecEnv.__init__(self, len(env_fns), self.observation_space, self.action_space)

    return InProcessLastVecEnv()


def make_train_vec_env(env_id: str, env_kwargs: dict[str, Any], n_envs: int, run_seed: int,
                       resume: int, start_method: str = "fork") -> Any:
    """``n_envs`` training envs. With more than one, all but the last step in subprocesses
    (forked by default: they start in a few seconds less than ``forkserver``'s, which re-imports
    everything; the workers run no torch, so the learner's thread pools do not matter to them)
    and the last in this process (:func:`_in_process_last_vec_env`)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    factories = [_EnvFactory(env_id, env_kwargs, _TrainSeeds(run_seed, resume, i))
                 for i in range(n_envs)]
    if n_envs == 1:
        return DummyVecEnv(factories)  # type: ignore[arg-type]
    return _in_process_last_vec_env(factories, start_method)  # type: ignore[arg-type]
