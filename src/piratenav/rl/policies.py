"""The policy models of §4.3.5 (fig. 4.3) as SB3 feature extractors.

Both CNNs read the ``Dict`` observation: ``image`` (SB3 transposes it to channels-first and
scales it to [0, 1]), ``state`` and, where the task has one, ``goal``; ``state`` and ``goal`` are
divided by their observation-space bounds so every input lies in [−1, 1] (no running statistics
to ship with a model).

* **old CNN** (fig. 4.3a, the previous work): conv 5 filters 5×5 → conv 10 filters 5×5 →
  flatten, joined with state and goal; then the actor and the critic each have two 64-unit tanh
  hidden layers (``net_arch``).
* **new CNN** (fig. 4.3b): conv 35 filters 3×3 → conv 35 filters 5×5 → flatten, joined with the
  state → a 128-unit ReLU hidden layer; the goal is joined *there*, so it enters the last hidden
  layer (128 ReLU units, ``net_arch``) directly.
* **LSTM**: the new CNN's extractor (goal joined at its output), then sb3-contrib
  RecurrentPPO's LSTM (``lstm_hidden_size``) and one 128-unit ReLU layer.
* **state MLP** (the top level's, not the thesis's): the scaled ``state`` alone, then
  ``mlp_hidden`` (default two 64-unit) tanh hidden layers for the actor and the critic each.

The thesis gives no strides; both convolutions use stride 2 (and no padding), which keeps the
flattened map at 1 690 (old) and 6 860 (new) features — the new map is ~4× the old, the
"higher dimension" §4.3.5 asks for — and a model file of a few MB.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from sb3_contrib.common.recurrent.policies import (
    RecurrentActorCriticPolicy,
    RecurrentMultiInputActorCriticPolicy,
)
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from piratenav.rl.config import PolicyConfig


def _bound(space: gym.spaces.Box) -> torch.Tensor:
    scale = np.maximum(np.abs(space.low), np.abs(space.high)).astype(np.float32)
    scale[~np.isfinite(scale) | (scale == 0)] = 1.0
    return torch.as_tensor(scale)


class _PirateExtractor(BaseFeaturesExtractor):
    """CNN over ``image`` + scaled ``state`` (+ ``goal``); see the module doc."""

    filters: tuple[int, int] = (5, 10)
    kernels: tuple[int, int] = (5, 5)

    def __init__(self, observation_space: gym.spaces.Dict, hidden: int = 0,
                 activation: type[nn.Module] = nn.Tanh, goal_at_last_layer: bool = False,
                 precision: str = "float32") -> None:
        image = observation_space["image"]
        state = observation_space["state"]
        goal = observation_space.spaces.get("goal")
        n_goal = int(goal.shape[0]) if goal is not None else 0
        # SB3 hands the image channels-first (VecTransposeImage)
        channels = image.shape[0] if image.shape[0] in (1, 3) else image.shape[-1]
        cnn = nn.Sequential(
            nn.Conv2d(channels, self.filters[0], self.kernels[0], stride=2), activation(),
            nn.Conv2d(self.filters[0], self.filters[1], self.kernels[1], stride=2), activation(),
            nn.Flatten())
        with torch.no_grad():
            side = image.shape[1]
            n_flat = int(cnn(torch.zeros(1, channels, side, side)).shape[1])
        n_in = n_flat + int(state.shape[0]) + (0 if goal_at_last_layer else n_goal)
        features = (hidden if hidden else n_in) + (n_goal if goal_at_last_layer else 0)
        super().__init__(observation_space, features_dim=features)
        self.cnn = cnn
        self.hidden = nn.Sequential(nn.Linear(n_in, hidden), activation()) if hidden else None
        self.goal_at_last_layer = goal_at_last_layer
        self.bfloat16 = precision == "bfloat16"
        self.has_goal = goal is not None
        self.register_buffer("state_scale", _bound(state))
        if goal is not None:
            self.register_buffer("goal_scale", _bound(goal))

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        # a channels-last image makes oneDNN pick its NHWC kernels (same weights and outputs up
        # to rounding; measured 1.1x (old CNN) and 1.6x (new CNN) faster per PPO minibatch)
        image = obs["image"].contiguous(memory_format=torch.channels_last)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bfloat16):
            features = self.cnn(image)
        parts = [features.float(), obs["state"] / self.state_scale]
        goal = obs["goal"] / self.goal_scale if self.has_goal else None
        if goal is not None and not self.goal_at_last_layer:
            parts.append(goal)
        x = torch.cat(parts, dim=1)
        if self.hidden is not None:
            x = self.hidden(x)
        if goal is not None and self.goal_at_last_layer:
            x = torch.cat([x, goal], dim=1)
        return x


class OldCNN(_PirateExtractor):
    """Fig. 4.3a: conv(5, 5×5) → conv(10, 5×5), tanh; joined with state and goal."""

    filters = (5, 10)
    kernels = (5, 5)

    def __init__(self, observation_space: gym.spaces.Dict, goal_at_last_layer: bool = False,
                 precision: str = "float32") -> None:
        super().__init__(observation_space, hidden=0, activation=nn.Tanh,
                         goal_at_last_layer=goal_at_last_layer, precision=precision)


class NewCNN(_PirateExtractor):
    """Fig. 4.3b: conv(35, 3×3) → conv(35, 5×5), ReLU; + state → 128 ReLU; goal joined after."""

    filters = (35, 35)
    kernels = (3, 5)

    def __init__(self, observation_space: gym.spaces.Dict, goal_at_last_layer: bool = True,
                 precision: str = "float32") -> None:
        super().__init__(observation_space, hidden=128, activation=nn.ReLU,
                         goal_at_last_layer=goal_at_last_layer, precision=precision)


class StateMLP(BaseFeaturesExtractor):
    """The ``state`` entry alone, divided by its observation-space bound (the image is not
    read): the top level's model, whose decisions turn on route geometry and flags that the
    state carries, and whose few hundred demonstrated decisions a CNN over the image would
    memorise rather than generalise."""

    def __init__(self, observation_space: gym.spaces.Dict) -> None:
        state = observation_space["state"]
        super().__init__(observation_space, features_dim=int(state.shape[0]))
        self.register_buffer("state_scale", _bound(state))

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        return obs["state"] / self.state_scale


#: SB3's Adam settings for PPO (eps 1e-5), with the fused kernel: one pass over all parameters
#: per step instead of a dozen small ops per tensor (the same update up to rounding).
OPTIMIZER_KWARGS: dict[str, Any] = {"eps": 1e-5, "fused": True}


def process_sequence(features: torch.Tensor, lstm_states: tuple[torch.Tensor, torch.Tensor],
                     episode_starts: torch.Tensor, lstm: nn.LSTM
                     ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
    """sb3-contrib's LSTM pass over padded sequences, in one call where no episode starts after
    a sequence's first step — always so in a PPO update, whose sequences are cut at episode
    starts — instead of one call per time step: the same arithmetic (reset the state where the
    first step starts an episode, then run the sequence), measured ~6x faster updates here."""
    n_seq = lstm_states[0].shape[1]
    starts = episode_starts.reshape((n_seq, -1)).swapaxes(0, 1)
    if starts.shape[0] == 1 or bool(torch.any(starts[1:] != 0)):
        return RecurrentActorCriticPolicy._process_sequence(features, lstm_states, episode_starts,
                                                            lstm)
    keep = (1.0 - starts[0]).view(1, n_seq, 1)
    sequence = features.reshape((n_seq, -1, lstm.input_size)).swapaxes(0, 1)
    output, states = lstm(sequence, (keep * lstm_states[0], keep * lstm_states[1]))
    return torch.flatten(output.transpose(0, 1), start_dim=0, end_dim=1), states


class PirateLstmPolicy(RecurrentMultiInputActorCriticPolicy):
    """sb3-contrib's ``MultiInputLstmPolicy`` with :func:`process_sequence`."""

    _process_sequence = staticmethod(process_sequence)  # type: ignore[assignment]


def policy_spec(config: PolicyConfig, log_std_init: float = 0.0) -> tuple[Any, dict[str, Any]]:
    """SB3 policy name and ``policy_kwargs`` for a :class:`PolicyConfig`."""
    if config.model == "state-mlp":
        return "MultiInputPolicy", {
            "features_extractor_class": StateMLP,
            "net_arch": {"pi": list(config.mlp_hidden), "vf": list(config.mlp_hidden)},
            "activation_fn": nn.Tanh, "log_std_init": log_std_init,
            "optimizer_kwargs": dict(OPTIMIZER_KWARGS)}
    if config.model == "old-cnn":
        goal_last = bool(config.goal_at_last_layer) if config.goal_at_last_layer is not None else False
        return "MultiInputPolicy", {
            "features_extractor_class": OldCNN,
            "features_extractor_kwargs": {"goal_at_last_layer": goal_last,
                                          "precision": config.cnn_precision},
            "net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": nn.Tanh,
            "log_std_init": log_std_init, "normalize_images": True,
            "optimizer_kwargs": dict(OPTIMIZER_KWARGS)}
    goal_last = True if config.goal_at_last_layer is None else bool(config.goal_at_last_layer)
    kwargs: dict[str, Any] = {
        "features_extractor_class": NewCNN,
        "features_extractor_kwargs": {"goal_at_last_layer": goal_last,
                                      "precision": config.cnn_precision},
        "net_arch": {"pi": [128], "vf": [128]}, "activation_fn": nn.ReLU,
        "log_std_init": log_std_init, "normalize_images": True,
        "optimizer_kwargs": dict(OPTIMIZER_KWARGS)}
    if config.model == "new-cnn":
        return "MultiInputPolicy", kwargs
    kwargs.update(lstm_hidden_size=config.lstm_hidden_size, n_lstm_layers=1,
                  shared_lstm=False, enable_critic_lstm=True)
    return PirateLstmPolicy, kwargs
