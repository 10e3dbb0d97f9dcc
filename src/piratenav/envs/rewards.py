"""Reward terms as pure functions (§4.2 eq. 4.1, §4.3.1 eq. 4.2).

Each returns one named term; a task adds them up, and ``info`` carries every term as
``reward_<name>``. Units: metres, radians, images as uint8 (H, W, 3).
"""

from __future__ import annotations

import numpy as np

from piratenav.pipes.route import wrap_angle

__all__ = ["clamping", "end_reward", "image_spread", "progress", "roll_error", "wrap_angle"]


def progress(previous_distance: float, distance: float, weight: float = 1000.0) -> float:
    """Eq. 4.2's first term: ``weight · (D_{t−1} − D_t)``, positive when getting closer."""
    return weight * (float(previous_distance) - float(distance))


def image_spread(image: np.ndarray, weight: float = 10.0) -> float:
    """Eq. 4.2's second term: ``weight · (σR + σG + σB)``, the per-channel standard deviations of
    the image scaled to [0, 1] (so the term lies in [0, 1.5·weight])."""
    px = np.asarray(image, dtype=np.float64).reshape(-1, image.shape[-1]) / 255.0
    return weight * float(px.std(axis=0).sum())


def end_reward(success: bool, wrong_target: bool, weight: float = 5000.0) -> float:
    """Eq. 4.2's R_e: +weight for the right target, −weight for the wrong one, else 0."""
    if success:
        return weight
    if wrong_target:
        return -weight
    return 0.0


def clamping(p0: np.ndarray, p2: np.ndarray, weight: float = 1.0) -> float:
    """Eq. 4.1's clamping component ``−weight · ‖p0 − p2‖⁴`` (the back clamping distance, m)."""
    return -weight * float(np.linalg.norm(np.asarray(p0) - np.asarray(p2))) ** 4


def roll_error(theta: float, goal: float, weight: float = 4.0) -> float:
    """Eq. 4.1's angle component ``−weight · |θ − θ_g|`` (the difference wrapped to (−π, π])."""
    return -weight * abs(wrap_angle(theta - goal))
