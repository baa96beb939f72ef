"""Choosing an off-screen OpenGL backend for MuJoCo, and failing with a message that says what to do.

MuJoCo reads ``MUJOCO_GL`` (and PyOpenGL reads ``PYOPENGL_PLATFORM``) once, when first imported,
so :func:`select_gl_backend` must run before anything imports ``mujoco``. It keeps a value the
user set, else picks EGL when ``libEGL`` is present and OSMesa when only ``libOSMesa`` is.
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


class GLUnavailableError(RuntimeError):
    """No usable OpenGL backend for off-screen rendering."""


def _library(name: str) -> bool:
    return ctypes.util.find_library(name) is not None


def select_gl_backend() -> str:
    """Set ``MUJOCO_GL`` / ``PYOPENGL_PLATFORM`` for headless rendering and return the backend name.

    Raises GLUnavailableError when the requested (or every headless) backend is missing.
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if requested:
        if requested not in INSTALL_HINT:
            raise GLUnavailableError(
                f"MUJOCO_GL={requested!r} is not a backend mjswarm can render with; set MUJOCO_GL=egl "
                "(apt-get install libegl1 libgl1-mesa-dri) or MUJOCO_GL=osmesa (apt-get install libosmesa6)"
            )
        backend = requested
    elif _library("EGL"):
        backend = "egl"
    elif _library("OSMesa"):
        backend = "osmesa"
    else:
        raise GLUnavailableError(f"EGL unavailable: {INSTALL_HINT['egl']}")
    if "mujoco" in sys.modules and os.environ.get("MUJOCO_GL", "").lower() != backend:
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
