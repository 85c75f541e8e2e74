#!/usr/bin/env bash
# Refresh the locks of the set-up scripts: lock/py3.X.txt and lock/py3.X-plain.txt, the exact
# versions and sha256 hashes that scripts/_venv.sh installs (pip --require-hashes).
#
#   bash scripts/lock.sh                  # re-resolve, keeping every pin the ranges still allow
#   bash scripts/lock.sh --upgrade        # newest releases within pyproject.toml's ranges
#   bash scripts/lock.sh -P numpy         # newest numpy only (--upgrade-package, repeatable)
#   bash scripts/lock.sh 3.12             # only the named Python versions (default: LOCK_PYTHONS)
#
# py3.X.txt is the full set-up: pyproject.toml's dependencies with the extras test, bench,
# physics, record and monitor, plus lock/build.in (pip and setuptools, which build the
# editable install without build isolation). py3.X-plain.txt is the plain tier (DPP_TIER=plain):
# the dependencies and the test extra only, constrained to the versions of py3.X.txt.
# Each is resolved for Linux (x86_64) with `uv pip compile --python-version 3.X`, whatever
# Python runs this script; every pin's hashes cover all files of that release, aarch64 and
# sdists included, and the script warns when an aarch64 resolution would pin differently.
# Only the locks of the Python that CI runs (3.11) are tested; the others are resolved only.
#
# uv is installed (pinned, UV_VERSION) into a tool venv, .venv-uv by default (DPP_UV_VENV).
# A refresh is an ordinary change: commit the lock files when `bash scripts/test.sh` passes
# on them (the first run after a refresh reinstalls .venv). `bash scripts/test.sh --latest`
# shows what an --upgrade would move, and runs the suite on it.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
UV_VERSION=0.13.8
LOCK_PYTHONS=(3.11 3.12 3.13)
EXTRAS=(test bench physics record monitor ros2)
PLATFORM=x86_64-unknown-linux-gnu
UV_VENV="${DPP_UV_VENV:-$ROOT/.venv-uv}"
PYTHON="${PYTHON:-python3}"

uv_args=()
pythons=()
while [ $# -gt 0 ]; do
  case "$1" in
    -U|--upgrade) uv_args+=(--upgrade) ;;
    -P|--upgrade-package) uv_args+=(--upgrade-package "${2:?$1 needs a package name}"); shift ;;
    3.*) pythons+=("$1") ;;
    -h|--help) sed -n '2,/^set -e/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "usage: bash scripts/lock.sh [--upgrade] [-P PACKAGE]... [3.X]..." >&2; exit 2 ;;
  esac
  shift
done
[ "${#pythons[@]}" -gt 0 ] || pythons=("${LOCK_PYTHONS[@]}")

if [ "$("$UV_VENV/bin/uv" --version 2>/dev/null | cut -d' ' -f2)" != "$UV_VERSION" ]; then
  echo "installing uv $UV_VERSION into $UV_VENV" >&2
  [ -x "$UV_VENV/bin/python" ] || "$PYTHON" -m venv "$UV_VENV"
  "$UV_VENV/bin/python" -m pip install -q "uv==$UV_VERSION"
fi
uv=("$UV_VENV/bin/uv" pip compile --quiet --no-config --custom-compile-command "bash scripts/lock.sh")
extras=()
for e in "${EXTRAS[@]}"; do extras+=(--extra "$e"); done

cd "$ROOT"
pins() { grep -E '^[A-Za-z0-9]' "$1" | cut -d' ' -f1; }
for v in "${pythons[@]}"; do
  full="lock/py$v.txt" plain="lock/py$v-plain.txt"
  echo "resolving $full and $plain" >&2
  "${uv[@]}" --generate-hashes --python-platform "$PLATFORM" --python-version "$v" "${uv_args[@]}" \
    pyproject.toml lock/build.in "${extras[@]}" -o "$full"
  "${uv[@]}" --generate-hashes --python-platform "$PLATFORM" --python-version "$v" "${uv_args[@]}" \
    pyproject.toml lock/build.in --extra test -c "$full" -o "$plain"
  # The same pins on aarch64? (a check only: nothing is written)
  arm="$(mktemp)"
  if ! "${uv[@]}" --no-annotate --python-platform aarch64-unknown-linux-gnu --python-version "$v" \
       pyproject.toml lock/build.in "${extras[@]}" -c "$full" -o "$arm" 2>&1; then
    echo "warning: Python $v on aarch64 cannot have the versions of $full (above)" >&2
  elif ! diff <(pins "$full") <(pins "$arm") >/dev/null; then
    echo "warning: on aarch64 Python $v would pin differently from $full:" >&2
    diff <(pins "$full") <(pins "$arm") | grep '^[<>]' >&2 || true
  fi
  rm -f "$arm"
done
git -C "$ROOT" status --short -- lock/ >&2 || true
