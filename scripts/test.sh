#!/usr/bin/env bash
# The checks and the whole test suite (extra arguments go to pytest).
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
cd "$ROOT"
"$VENV/bin/ruff" check src/
"$VENV/bin/mypy" src/
exec "$VENV/bin/python" -m pytest "$@"
