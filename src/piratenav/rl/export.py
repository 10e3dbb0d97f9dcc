"""Export a trained sub-policy as ONNX, for the robot's own computer (no torch there).

The graph takes the observation exactly as the env gives it and returns the action exactly as
the env takes it:

* inputs ``image`` (uint8, N×64×64×3, channels last), ``state`` (float32, N×n) and, where the
  task has one, ``goal`` (float32, N×1); the batch axis N is dynamic;
* output ``action`` (float32, N×m): the Gaussian's *mean*, clipped to the action space
  ([−1, 1]) — what SB3's ``predict(deterministic=True)`` returns.

Everything SB3 does around the network is inside the graph: the channels-first transpose and
the scaling of the image to [0, 1], the observation normalisation of a ``vecnormalize.pkl``
saved beside the model (where it normalises observations; this project's runs normalise only
rewards, which do not touch acting), and the final clip.

A recurrent (RecurrentPPO, ``policy.model=lstm``) policy has three more inputs, ``lstm_h`` and
``lstm_c`` (float32, 1×N×H: the actor LSTM's state, zeros at the first step) and
``episode_start`` (float32, N: 1 where an episode starts, which zeroes that row's state), and
two more outputs, ``lstm_h_out`` and ``lstm_c_out``, the state to feed to the next step.

The file's metadata carries the agent (``piratenav.agent``), the run config the policy was
trained with (``piratenav.config``, JSON; empty when unknown) and whether it is recurrent, so
``piratenav eval AGENT --onnx FILE`` builds the same env as for the torch model.

The legacy TorchScript exporter (``dynamo=False``, opset 17) is used: the graph is a plain
convolution / linear / LSTM stack that it traces exactly, and it needs no further packages.
"""

from __future__ import annotations

import json
import os
import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from piratenav.errors import InputError
from piratenav.rl.config import RunConfig
from piratenav.tasks import agent_task

OPSET = 17
OBS_KEYS = ("image", "state", "goal")
STATE_KEYS = ("lstm_h", "lstm_c")
META_AGENT = "piratenav.agent"
META_CONFIG = "piratenav.config"
META_RECURRENT = "piratenav.recurrent"


def load_obs_norm(model_path: Path) -> Any | None:
    """The ``VecNormalize`` saved beside ``model_path`` when it normalises observations, else
    None (a reward-only one changes nothing at acting time)."""
    path = model_path.parent / "vecnormalize.pkl"
    if not path.is_file():
        return None
    try:
        with open(path, "rb") as fh:
            norm = pickle.load(fh)
    except Exception as err:  # noqa: BLE001 - any unpickling failure is a bad file
        raise InputError("--policy", f"{path}: not a VecNormalize file ({err})") from None
    return norm if getattr(norm, "norm_obs", False) else None


def normalize_obs(norm: Any | None, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``obs`` as the policy saw it in training (``norm``'s ``normalize_obs``; as is without)."""
    return obs if norm is None else norm.normalize_obs(obs)


def _policy_graph(model: Any, norm: Any | None) -> tuple[Any, list[str], bool]:
    """A torch module: env observation (+ LSTM state) -> clipped mean action (+ next state)."""
    import gymnasium as gym
    import torch
    from stable_baselines3.common.preprocessing import (is_image_space,
                                                        is_image_space_channels_first,
                                                        preprocess_obs)
    from torch import nn

    policy = model.policy
    space = policy.observation_space
    action_space = policy.action_space
    if not isinstance(action_space, gym.spaces.Box):
        raise InputError("--policy", f"only continuous (Box) action spaces export; this policy "
                                     f"has {action_space}")
    keys = [k for k in OBS_KEYS if k in space.spaces]
    extra = sorted(set(space.spaces) - set(keys))
    if extra:
        raise InputError("--policy", f"observation keys {extra} are not image/state/goal")
    recurrent = hasattr(policy, "lstm_actor")

    class PolicyGraph(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.policy = policy
            self.transpose = {k: bool(is_image_space(space[k])
                                      and is_image_space_channels_first(space[k]))
                              for k in keys}
            self.norm_keys: list[str] = []
            self.clip_obs = 0.0
            if norm is not None:
                self.clip_obs = float(norm.clip_obs)
                for k in keys:
                    if k in (norm.norm_obs_keys or keys):
                        rms = norm.obs_rms[k]
                        std = np.sqrt(rms.var + norm.epsilon)
                        self.register_buffer(f"mean_{k}", torch.as_tensor(rms.mean).float())
                        self.register_buffer(f"std_{k}", torch.as_tensor(std).float())
                        self.norm_keys.append(k)
            self.register_buffer("low", torch.as_tensor(action_space.low, dtype=torch.float32))
            self.register_buffer("high", torch.as_tensor(action_space.high, dtype=torch.float32))

        def forward(self, *inputs: torch.Tensor) -> Any:
            obs: dict[str, torch.Tensor] = {}
            for k, x in zip(keys, inputs):
                if k in self.norm_keys:
                    x = (x.float() - getattr(self, f"mean_{k}")) / getattr(self, f"std_{k}")
                    x = torch.clamp(x, -self.clip_obs, self.clip_obs)
                obs[k] = x.permute(0, 3, 1, 2) if self.transpose[k] else x
            obs = preprocess_obs(obs, space, normalize_images=policy.normalize_images)
            features = policy.pi_features_extractor(obs)
            if recurrent:
                h, c, start = inputs[len(keys):]
                keep = (1.0 - start).view(1, -1, 1)
                out, (h, c) = policy.lstm_actor(features.unsqueeze(0), (keep * h, keep * c))
                features = out.squeeze(0)
            mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
            if policy.squash_output:  # tanh-squashed Gaussian: mode in [-1, 1], then unscaled
                action = self.low + 0.5 * (torch.tanh(mean) + 1.0) * (self.high - self.low)
            else:
                action = torch.maximum(torch.minimum(mean, self.high), self.low)
            return (action, h, c) if recurrent else action

    graph = PolicyGraph()
    graph.eval()
    return graph, keys, recurrent


def _example_inputs(model: Any, keys: list[str], recurrent: bool, n: int = 2) -> tuple[Any, ...]:
    import torch
    from stable_baselines3.common.preprocessing import (is_image_space,
                                                        is_image_space_channels_first)

    space = model.policy.observation_space
    out: list[Any] = []
    for k in keys:
        shape = tuple(space[k].shape)
        if is_image_space(space[k]) and is_image_space_channels_first(space[k]):
            shape = (*shape[1:], shape[0])
            out.append(torch.zeros((n, *shape), dtype=torch.uint8))
        else:
            out.append(torch.zeros((n, *shape), dtype=torch.float32))
    if recurrent:
        lstm = model.policy.lstm_actor
        out += [torch.zeros((lstm.num_layers, n, lstm.hidden_size)) for _ in STATE_KEYS]
        out.append(torch.ones((n,)))
    return tuple(out)


def check_out_path(out: str | Path) -> Path:
    """``out`` as a Path whose folder exists and which is not a folder itself."""
    path = Path(out)
    if path.is_dir():
        raise InputError("--onnx", f"{path} is a folder; give a file name such as policy.onnx")
    if not path.parent.is_dir():
        raise InputError("--onnx", f"folder {path.parent} does not exist")
    return path


def export_onnx(agent: str, out: str | Path, policy: str | Path | None = None) -> dict[str, Any]:
    """Write ``agent``'s policy (the shipped one, or ``policy``: a run dir or model zip) to
    ``out`` as ONNX (see the module doc); atomically: a failed export leaves no file."""
    import onnx
    import torch

    from piratenav.rl.evaluate import load_model, resolve_policy

    agent_task(agent)
    path = check_out_path(out)
    model_path, config = resolve_policy(agent, policy)
    model = load_model(model_path, config)
    norm = load_obs_norm(model_path)
    graph, keys, recurrent = _policy_graph(model, norm)
    inputs = [*keys, *(list(STATE_KEYS) + ["episode_start"] if recurrent else [])]
    outputs = ["action", *([f"{k}_out" for k in STATE_KEYS] if recurrent else [])]
    axes: dict[str, dict[int, str]] = {k: {0: "batch"} for k in [*keys, "episode_start", "action"]}
    axes.update({k: {1: "batch"} for k in [*STATE_KEYS, *(f"{k}_out" for k in STATE_KEYS)]})
    axes = {k: v for k, v in axes.items() if k in inputs or k in outputs}
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the legacy exporter's deprecation and LSTM notes
            torch.onnx.export(graph, _example_inputs(model, keys, recurrent), str(tmp),
                              input_names=inputs, output_names=outputs, dynamic_axes=axes,
                              opset_version=OPSET, dynamo=False, do_constant_folding=True)
        proto = onnx.load(str(tmp))
        meta = {META_AGENT: agent, META_CONFIG: config.to_json() if config is not None else "",
                META_RECURRENT: json.dumps(recurrent)}
        for key, value in meta.items():
            entry = proto.metadata_props.add()
            entry.key, entry.value = key, value
        proto.doc_string = f"piratenav {agent} policy from {model_path.name}: mean action"
        onnx.checker.check_model(proto)
        onnx.save(proto, str(tmp))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return {"agent": agent, "policy": str(model_path), "onnx": str(path), "inputs": inputs,
            "outputs": outputs, "recurrent": recurrent, "obs_norm": norm is not None,
            "opset": OPSET}


class OnnxPolicy:
    """An exported policy run by onnxruntime on the CPU; ``act(obs)`` for one env, with the LSTM
    state kept between calls of a recurrent policy (``reset()`` at every episode start)."""

    def __init__(self, path: str | Path, field: str = "--onnx") -> None:
        import onnxruntime as ort

        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(field, f"no such file: {self.path}")
        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        options.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(str(self.path), sess_options=options,
                                                providers=["CPUExecutionProvider"])
        except Exception as err:  # noqa: BLE001 - onnxruntime raises its own untyped errors
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise InputError(field, f"{self.path}: not an ONNX model ({first})") from None
        meta = self.session.get_modelmeta().custom_metadata_map
        self.agent: str | None = meta.get(META_AGENT)
        self.config: RunConfig | None = None
        if meta.get(META_CONFIG):
            try:
                self.config = RunConfig(**json.loads(meta[META_CONFIG]))
            except Exception:  # noqa: BLE001 - a damaged or foreign config entry
                raise InputError(field, f"{self.path}: its {META_CONFIG} entry is not a run "
                                        f"config") from None
        self.inputs = {i.name: i for i in self.session.get_inputs()}
        self.keys = [k for k in OBS_KEYS if k in self.inputs]
        # a state MLP's graph has no image input (the exporter drops inputs a graph ignores)
        if "state" not in self.inputs:
            raise InputError(field, f"{self.path}: not a piratenav policy (inputs "
                                    f"{', '.join(self.inputs)})")
        self.recurrent = "lstm_h" in self.inputs
        self._state: list[np.ndarray] | None = None
        self._start = True

    def reset(self) -> None:
        """Forget the LSTM state: the next call starts an episode."""
        self._state = None
        self._start = True

    def run(self, feeds: dict[str, np.ndarray]) -> list[np.ndarray]:
        """The raw outputs for a batch of named inputs."""
        return self.session.run(None, feeds)  # type: ignore[no-any-return]

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The action for one env's observation (a batch of one)."""
        feeds = {k: np.asarray(obs[k], dtype=np.uint8 if k == "image" else np.float32)[None]
                 for k in self.keys}
        if self.recurrent:
            if self._state is None:
                shape = [1, 1, int(self.inputs["lstm_h"].shape[2])]
                self._state = [np.zeros(shape, np.float32), np.zeros(shape, np.float32)]
            feeds.update(lstm_h=self._state[0], lstm_c=self._state[1],
                         episode_start=np.array([1.0 if self._start else 0.0], np.float32))
            action, h, c = self.run(feeds)
            self._state = [h, c]
            self._start = False
        else:
            (action,) = self.run(feeds)
        return action[0]  # type: ignore[no-any-return]
