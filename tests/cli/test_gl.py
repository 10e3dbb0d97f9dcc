"""``select_gl_backend``: EGL, then OSMesa, when there is no display and nothing was chosen."""

from __future__ import annotations

import os
import sys

import pytest

from piratenav.apps import gl
from piratenav.errors import InputError


@pytest.fixture
def headless(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    for name in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)  # restored after the test
    monkeypatch.setattr(sys, "platform", "linux")
    return monkeypatch


@pytest.mark.parametrize("present, expected", [
    ({"libEGL.so.1", "libOSMesa.so"}, "egl"), ({"libOSMesa.so"}, "osmesa"), (set(), None)])
def test_headless_choice(headless: pytest.MonkeyPatch, present: set[str],
                         expected: str | None) -> None:
    headless.setattr(gl, "_loadable", lambda names: bool(present & set(names)))
    assert gl.select_gl_backend() == expected
    assert os.environ.get("MUJOCO_GL") == expected


def test_a_display_or_a_choice_is_left_alone(headless: pytest.MonkeyPatch) -> None:
    headless.setattr(gl, "_loadable", lambda names: True)
    headless.setenv("DISPLAY", ":0")
    assert gl.select_gl_backend() is None and "MUJOCO_GL" not in os.environ
    headless.setenv("MUJOCO_GL", "osmesa")
    assert gl.select_gl_backend() == "osmesa"


def test_too_late_once_mujoco_is_loaded(headless: pytest.MonkeyPatch) -> None:
    headless.setattr(gl, "_loadable", lambda names: True)
    headless.setitem(sys.modules, "mujoco", object())
    assert gl.select_gl_backend() is None and "MUJOCO_GL" not in os.environ


def test_unknown_backend_names_mujoco_gl(headless: pytest.MonkeyPatch) -> None:
    headless.setenv("MUJOCO_GL", "vulkan")
    with pytest.raises(InputError) as err:
        gl.select_gl_backend()
    assert err.value.field == "MUJOCO_GL" and "egl, osmesa, glfw" in err.value.message
