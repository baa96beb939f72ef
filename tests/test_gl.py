"""mjswarm/gl.py, the one owner of MUJOCO_GL: the user's value wins, else EGL headless on Linux, else MuJoCo's own."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

CODE = ("import os, mjswarm.envs.mujoco, mujoco; "
        "print(os.environ.get('MUJOCO_GL', ''), os.environ.get('PYOPENGL_PLATFORM', ''))")


def chosen(**env: str) -> list[str]:
    base = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY",
                                                               "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", CODE], env={**base, **env}, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split() or [""]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the headless default is Linux's")
def test_headless_linux_gets_a_headless_backend():
    assert chosen()[0] in ("egl", "osmesa")


def test_the_users_choice_wins():
    assert chosen(MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa") == ["osmesa", "osmesa"]


def test_a_display_keeps_mujocos_default():
    assert chosen(DISPLAY=":0") == [""]
