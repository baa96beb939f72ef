"""The one owner of MuJoCo's OpenGL backend (``MUJOCO_GL``, ``PYOPENGL_PLATFORM``).

MuJoCo reads ``MUJOCO_GL`` (and PyOpenGL reads ``PYOPENGL_PLATFORM``) once, when first imported,
so :func:`select_gl_backend` must run before anything imports ``mujoco``: the MuJoCo backend calls
it on import (``strict=False``), the video recorders before they render (``strict=True``).

The rule: a ``MUJOCO_GL`` the user set wins; otherwise, on Linux without a display, a headless
backend (EGL when ``libEGL`` is present, OSMesa when only ``libOSMesa`` is); otherwise MuJoCo's own
default (a display's GLFW). Importing this module imports neither mujoco nor OpenGL.
"""

from __future__ import annotations

import ctypes.util
import os
import sys

HEADLESS = ("egl", "osmesa")
INSTALL_HINT = {
    "egl": "apt-get install libegl1 libgl1-mesa-dri libopengl0, or set MUJOCO_GL=osmesa with libosmesa6 installed",
    "osmesa": "apt-get install libosmesa6, or set MUJOCO_GL=egl with libegl1 libgl1-mesa-dri installed",
    "glfw": "it needs a display; for headless rendering set MUJOCO_GL=egl (apt-get install libegl1 libgl1-mesa-dri)",
    "glx": "it needs a display; for headless rendering set MUJOCO_GL=egl (apt-get install libegl1 libgl1-mesa-dri)",
}


_LIVE_CONTEXTS = [0]


def context_opened() -> None:
    """Count a GL context this process created (the occupancy renderer's), so a soak can see a leak."""
    _LIVE_CONTEXTS[0] += 1


def context_closed() -> None:
    _LIVE_CONTEXTS[0] -= 1


def live_contexts() -> int:
    """GL contexts of mjswarm's occupancy renderers open in this process now."""
    return _LIVE_CONTEXTS[0]


class GLUnavailableError(RuntimeError):
    """No usable OpenGL backend for off-screen rendering."""


def _library(name: str) -> bool:
    return ctypes.util.find_library(name) is not None


def _headless() -> bool:
    """Linux with no X11 or Wayland display."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def select_gl_backend(strict: bool = True) -> str:
    """Set ``MUJOCO_GL`` / ``PYOPENGL_PLATFORM`` by the rule above and return the backend name
    (``"default"`` where MuJoCo's own choice is kept).

    ``strict``: raise GLUnavailableError when the requested backend is unknown, when no headless
    library is installed, or when mujoco was imported before the variable was set. Without it
    (importing the MuJoCo backend, which renders only for ``env.occupancy=rendered``) nothing is
    raised and nothing is changed once mujoco is imported; the renderer reports a failure itself.
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not strict and "mujoco" in sys.modules:
        return requested or "default"
    if requested:
        if strict and requested not in INSTALL_HINT:
            raise GLUnavailableError(
                f"MUJOCO_GL={requested!r} is not a backend mjswarm can render with; set MUJOCO_GL=egl "
                "(apt-get install libegl1 libgl1-mesa-dri) or MUJOCO_GL=osmesa (apt-get install libosmesa6)"
            )
        backend = requested
    elif not _headless():
        return "default"
    elif _library("EGL"):
        backend = "egl"
    elif _library("OSMesa"):
        backend = "osmesa"
    elif strict:
        raise GLUnavailableError(f"EGL unavailable: {INSTALL_HINT['egl']}")
    else:
        backend = "egl"  # the occupancy renderer explains the failure, if it is ever used
    if strict and "mujoco" in sys.modules and os.environ.get("MUJOCO_GL", "").lower() != backend:
        # Too late to switch: mujoco already bound its GL backend at import.
        raise GLUnavailableError(
            f"mujoco was imported before MUJOCO_GL was set; set MUJOCO_GL={backend} in the environment"
        )
    os.environ["MUJOCO_GL"] = backend
    if backend in HEADLESS:
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend


def create_renderer(model, height: int, width: int, max_geom: int = 4000):
    """A ``mujoco.Renderer``; turns the many ways a GL context can fail into one clear error."""
    import mujoco

    backend = os.environ.get("MUJOCO_GL", "").lower() or "default"
    try:
        return mujoco.Renderer(model, height=height, width=width, max_geom=max_geom)
    except ValueError:
        raise  # framebuffer size: a caller error, already well explained by mujoco
    except Exception as exc:  # ImportError, RuntimeError, mujoco.FatalError, OpenGL.error.* ...
        hint = INSTALL_HINT.get(backend, INSTALL_HINT["egl"])
        raise GLUnavailableError(f"{backend.upper()} unavailable ({type(exc).__name__}: {exc}): {hint}") from exc
