"""Headless OpenGL for MuJoCo's renderer: choose a backend that works when nobody chose one (as dm_control does).

MuJoCo reads `MUJOCO_GL` once, when `mujoco` is first imported, and on Linux without it takes GLFW, which
needs a display. So `prosthetic_grasp` calls `choose_backend()` before it imports MuJoCo: with no
`MUJOCO_GL` and no display it picks the first headless library present (EGL, then OSMesa). Where MuJoCo was
imported earlier, `make_renderer` puts the chosen backend's context in place before the first renderer.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mujoco

HEADLESS_BACKENDS: dict[str, str] = {"egl": "EGL", "osmesa": "OSMesa"}
"""Headless MUJOCO_GL backends, in order of preference, and the shared library each needs."""


def has_display() -> bool:
    """Whether an X or Wayland display is there (always true off Linux, where MuJoCo uses the native one)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def headless_backend() -> str | None:
    """The first headless backend whose library this machine has, or None."""
    return next((name for name, lib in HEADLESS_BACKENDS.items() if ctypes.util.find_library(lib)), None)


def choose_backend() -> str | None:
    """Set MUJOCO_GL to a working headless backend unless the user set it or a display is there; returns it."""
    if "MUJOCO_GL" in os.environ:
        return os.environ["MUJOCO_GL"]
    if has_display():
        return None
    backend = headless_backend()
    if backend is not None:
        os.environ["MUJOCO_GL"] = backend
    return backend


def missing_backend() -> str | None:
    """Why nothing can render offscreen here (no display and no headless library), or None when something can."""
    if choose_backend() is not None or has_display():
        return None
    return ("no OpenGL backend to render with: no display, and neither libEGL nor libOSMesa is installed; "
            "install libegl1 libegl-mesa0 libgl1-mesa-dri (Debian/Ubuntu) or libosmesa6, or set MUJOCO_GL")  # fmt: skip


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A `mujoco.Renderer` on the chosen backend, even when MuJoCo was imported before it was chosen."""
    import mujoco
    from mujoco.rendering.classic import gl_context

    backend = choose_backend()
    imported_with = getattr(gl_context, "_MUJOCO_GL", backend)
    if backend in HEADLESS_BACKENDS and imported_with != backend:
        gl_context.GLContext = importlib.import_module(f"mujoco.{backend}").GLContext
        gl_context._MUJOCO_GL = backend
    return mujoco.Renderer(model, height, width)
