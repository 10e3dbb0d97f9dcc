"""Pretrained policies shipped with the package, one folder per agent::

    policies/clamp_drive/model.zip   SB3 PPO model (piratenav.rl)
    policies/clamp_drive/card.json   config, timesteps, wall time, machine, seed, eval result
    policies/clamp_drive/card.md     the same for people

The sub-policies' folders are named after their tasks; ``policies/traverse/`` holds the
learned top level (§4.4), which ``piratenav traverse --top learned`` drives with;
``policies/explore/`` the learned exploration top level (§4.5, ``piratenav/Explore-v0``), which
``piratenav explore --top learned`` explores with.
``piratenav eval AGENT`` uses them by default, and the top level's options pick up a
sub-policy as soon as its folder holds a ``model.zip``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from piratenav.errors import InputError

ROOT = Path(__file__).resolve().parent


def policy_dir(agent: str) -> Path:
    return ROOT / agent.replace("-", "_")


def available() -> list[str]:
    """Agents with a shipped policy."""
    return sorted(p.name.replace("_", "-") for p in ROOT.iterdir()
                  if p.is_dir() and (p / "model.zip").is_file())


def shipped_policy(agent: str) -> Path:
    """The shipped model zip of ``agent``; an :class:`InputError` when none ships."""
    path = policy_dir(agent) / "model.zip"
    if not path.is_file():
        have = ", ".join(available()) or "none"
        raise InputError("--policy", f"no shipped policy for {agent} (shipped: {have}); "
                                     f"give --policy PATH")
    return path


def card(agent: str) -> dict[str, Any]:
    """The shipped policy's ``card.json``."""
    shipped_policy(agent)
    return json.loads((policy_dir(agent) / "card.json").read_text(encoding="utf-8"))
