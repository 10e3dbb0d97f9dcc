"""Compiled per-ray loops of the depth camera (numba), for the parts numpy does badly.

A corner's torus is reached by few rays (tens, behind the straight in front of the camera), and
its root finder iterates: as numpy array code that is ~170 calls on tiny arrays, ~150 µs of
call overhead per frame. The loop below does the same float32 arithmetic per ray, in the same
order, with the same rounds and stopping rules as the array code it replaces, so the images are
unchanged (``tests/sim/test_camera.py`` checks both paths bit for bit).

Compiled on first use and cached next to this file (``cache=True``), so a new process pays ~1 s
once per installation, not per run.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_TWO = np.float32(2.0)


@njit(cache=True, inline="always", error_model="numpy")
def _steps(t, b, alpha, beta, gamma, k0, n):  # type: ignore[no-untyped-def]
    """``n`` majorant steps of one ray (:func:`piratenav.sim.camera._majorant`)."""
    for _ in range(n):
        v = alpha * t + beta
        rho = np.sqrt((v + beta) * t + gamma)
        rp = v / rho
        bk = b - rp
        t = np.sqrt(bk * bk - (k0 + _TWO * (rp * t - rho))) - bk
    return t


@njit(cache=True, inline="always", error_model="numpy")
def _gap(t, b, alpha, beta, gamma, k0):  # type: ignore[no-untyped-def]
    """G(τ) of one ray (:func:`piratenav.sim.camera._gap_fn`)."""
    return t * (t + _TWO * b) + k0 - _TWO * np.sqrt(((alpha * t + beta) + beta) * t + gamma)


@njit(cache=True, error_model="numpy")
def torus_march(t0: np.ndarray, b: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
                gamma: np.float32, k0: np.float32, hi_t: np.ndarray, tol: np.float32,
                iterations: int, extra_rounds: int, out: np.ndarray,
                lower: np.ndarray) -> int:
    """Majorant rounds of every ray of one torus (units of R, float32): ``out`` gets the hit or
    inf; a ray still undecided after the extra rounds gets ``out`` inf and its iterate (a lower
    bound of its root) in ``lower``, NaN elsewhere, for the closed form. Returns their count."""
    inf = np.float32(np.inf)
    undecided = 0
    for j in range(t0.shape[0]):
        bj, aj, be, hj = b[j], alpha[j], beta[j], hi_t[j]
        lower[j] = np.nan
        t = _steps(t0[j], bj, aj, be, gamma, k0, iterations)
        on_wall = abs(_gap(t, bj, aj, be, gamma, k0)) <= tol
        if t != t:  # on the rim of the port it entered by: it hits there
            t = t0[j]
            on_wall = True
        if not t < hj:
            out[j] = inf
            continue
        if on_wall:
            out[j] = t
            continue
        out[j] = inf
        decided = False
        for _ in range(extra_rounds):
            t = _steps(t, bj, aj, be, gamma, k0, iterations)
            if t != t or abs(_gap(t, bj, aj, be, gamma, k0)) <= tol:
                out[j] = t if t < hj else inf
                decided = True
                break
            if not t < hj:
                decided = True
                break
        if not decided:
            lower[j] = t
            undecided += 1
    return undecided
