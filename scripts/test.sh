#!/usr/bin/env bash
# The checks and the whole test suite: ruff check, ruff format --check, mypy, then pytest
# (extra arguments go to pytest),
# in the locked venv that scripts/_venv.sh makes (.venv; DPP_TIER=plain: .venv-plain).
#
#   bash scripts/test.sh [PYTEST ARGS]            # the locked set-up (what CI runs)
#   bash scripts/test.sh --latest [PYTEST ARGS]   # the same in .venv-latest: the newest releases
#                                                 # that pyproject.toml allows, not locked; first
#                                                 # a list of what differs from the lock
#   bash scripts/test.sh -m "not slow and not browser and not firmware and not physics and not ros2"
#                                                 # the fast tier: pyproject.toml's marks
# The exit code is that of the first check that fails, else pytest's.
args=()
for a in "$@"; do
  if [ "$a" = --latest ]; then export DPP_TIER=latest; else args+=("$a"); fi
done
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
source "$(dirname "${BASH_SOURCE[0]}")/_system.sh"
cd "$ROOT"
# MuJoCo picks its graphics back end when first imported: offscreen, Mesa's EGL.
export MUJOCO_GL="${MUJOCO_GL:-egl}"
"$VENV/bin/ruff" check src/ tests/ scripts/
"$VENV/bin/ruff" format --check src/ tests/ scripts/
"$VENV/bin/mypy" src/
exec "$VENV/bin/python" -m pytest ${args[@]+"${args[@]}"}
