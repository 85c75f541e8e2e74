#!/usr/bin/env bash
# The checks and the whole test suite (extra arguments go to pytest).
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
source "$(dirname "${BASH_SOURCE[0]}")/_system.sh"
cd "$ROOT"
# MuJoCo picks its graphics back end when first imported: offscreen, Mesa's EGL.
export MUJOCO_GL="${MUJOCO_GL:-egl}"
"$VENV/bin/ruff" check src/ tests/
"$VENV/bin/mypy" src/
exec "$VENV/bin/python" -m pytest "$@"
