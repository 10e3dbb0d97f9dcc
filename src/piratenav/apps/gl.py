"""Pick MuJoCo's OpenGL backend before ``mujoco`` is imported, so rendering works headless.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, and defaults to GLFW, which
needs a display. Nothing in this module imports ``mujoco``.
"""

from __future__ import annotations

import ctypes
import os
import sys

from piratenav.errors import InputError

#: What to tell a user: the backends worth setting (MuJoCo also takes a few synonyms).
GL_BACKENDS = ("egl", "osmesa", "glfw")
_ACCEPTED = (*GL_BACKENDS, "glx", "", "enable", "enabled", "on", "true", "1",
             "disable", "disabled", "off", "false", "0")
#: Shared libraries whose presence makes a headless backend worth trying, in order of preference.
_HEADLESS = (("egl", ("libEGL.so.1", "libEGL.so")),
             ("osmesa", ("libOSMesa.so", "libOSMesa.so.8", "libOSMesa.so.6")))


def _loadable(names: tuple[str, ...]) -> bool:
    for name in names:
        try:
            ctypes.CDLL(name)
        except OSError:
            continue
        return True
    return False


def select_gl_backend() -> str | None:
    """Set ``MUJOCO_GL`` to EGL, else OSMesa, when it is unset and there is no display; return
    the backend in force (``None``: MuJoCo's default). Too late once ``mujoco`` is imported: then
    only the current value is reported. A value MuJoCo would refuse is an :class:`InputError`."""
    chosen = os.environ.get("MUJOCO_GL")
    if chosen is not None:
        if chosen.strip().lower() not in _ACCEPTED:
            raise InputError("MUJOCO_GL", f"unknown OpenGL backend {chosen!r} "
                                          f"(allowed: {', '.join(GL_BACKENDS)})")
        return chosen
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if sys.platform != "linux" or "mujoco" in sys.modules or display:
        return None
    for backend, libraries in _HEADLESS:
        if _loadable(libraries):
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None
