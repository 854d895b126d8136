#!/usr/bin/env bash
# Installs prosthetic-grasp into ./.venv, with what headless rendering needs, on a fresh Debian/Ubuntu machine.
# Usage: bash scripts/install.sh        (idempotent; re-run after pulling)
set -euo pipefail
cd "$(dirname "$0")/.."

# OpenGL for headless rendering (MUJOCO_GL=egl through Mesa). Skipped when already present or not root.
if ! ldconfig -p 2>/dev/null | grep -q libEGL_mesa; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null
  else
    echo "note: install libegl1 libegl-mesa0 libgl1-mesa-dri (Debian names) for headless rendering" >&2
  fi
fi

PYTHON=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
# constraints.txt pins torch to the CPU build these machines carry; elsewhere the same release comes from PyPI.
.venv/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e ".[test]"
echo "installed: $(.venv/bin/prosthetic-grasp --help >/dev/null && echo prosthetic-grasp) in .venv"
