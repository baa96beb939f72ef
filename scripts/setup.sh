#!/usr/bin/env bash
# Idempotent set-up on Debian 12 / Python 3.11: Debian libraries for EGL rendering, a virtual
# env in .venv and the pinned packages of requirements.lock. Sourced by train.sh and test.sh.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

debs="libegl1 libgl1-mesa-dri libopengl0 libosmesa6 libglvnd0"
missing=""
for p in $debs; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "[setup] installing Debian packages:$missing"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq --no-install-recommends $missing >/dev/null
  else
    echo "[setup] missing Debian packages:$missing (run as root, or: sudo apt-get install$missing)" >&2
  fi
fi

py=${PYTHON:-python3.11}
command -v "$py" >/dev/null 2>&1 || py=python3
stamp=".venv/.mjswarm-$(cat requirements.lock requirements-nodeps.lock pyproject.toml | sha1sum | cut -c1-12)"
if [ ! -f "$stamp" ]; then
  echo "[setup] creating .venv with $("$py" --version) and the pinned packages"
  [ -x .venv/bin/python ] || "$py" -m venv .venv
  quiet() { "$@" 2> >(grep -v -e "is ignored: it is neither" -e "WheelFile" -e "with strategy" >&2); }
  quiet .venv/bin/python -m pip install -q -c requirements.lock -r requirements.lock
  quiet .venv/bin/python -m pip install -q --no-deps -r requirements-nodeps.lock  # see its header
  quiet .venv/bin/python -m pip install -q --no-deps --no-build-isolation -e .
  rm -f .venv/.mjswarm-*
  touch "$stamp"
fi
export MUJOCO_GL=${MUJOCO_GL:-egl}
export PYOPENGL_PLATFORM=${PYOPENGL_PLATFORM:-$MUJOCO_GL}
