# Sourced by the set-up scripts (demo.sh, test.sh): create or reuse the virtual environment
# and install into it the exact versions of the lock, lock/py3.X.txt for its Python 3.X,
# every file checked against the lock's sha256 hashes (pip --require-hashes). The project
# itself is then installed editable (--no-deps --no-build-isolation: built with the locked
# setuptools). It installs again only when the lock or pyproject.toml has changed, and then
# also removes what the lock does not name, so the venv holds the lock and nothing else.
#
#   DPP_TIER=full    (default) .venv: the dependencies and the extras test, bench, physics,
#                    record and monitor (lock/py3.X.txt)
#   DPP_TIER=plain   .venv-plain: the dependencies and the test tools only
#                    (lock/py3.X-plain.txt); the tests whose extras are missing skip
#   DPP_TIER=latest  .venv-latest: not locked; the newest releases that pyproject.toml's ranges
#                    allow, upgraded on every use (scripts/test.sh --latest)
#   DPP_VENV=DIR     the venv's location instead of the tier's default
#   PYTHON=EXE       the interpreter that makes a new venv (default python3; >= 3.11)
#
# The locks are made by scripts/lock.sh (Python 3.11, 3.12, 3.13). pip's own configuration
# (indexes, find-links, constraints, certificates) applies as usual; the hashes decide what
# may be installed.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TIER="${DPP_TIER:-full}"
case "$TIER" in
  full) VENV="${DPP_VENV:-$ROOT/.venv}" lock_suffix="" ;;
  plain) VENV="${DPP_VENV:-$ROOT/.venv-plain}" lock_suffix="-plain" ;;
  latest) VENV="${DPP_VENV:-$ROOT/.venv-latest}" lock_suffix="" ;;
  *) echo "DPP_TIER is full, plain or latest, not '$TIER'" >&2; exit 2 ;;
esac
PYTHON="${PYTHON:-python3}"
EXTRAS="test,bench,physics,record,monitor,ros2"

# The venv's Python, or the one that will make it, decides the lock.
if [ -x "$VENV/bin/python" ]; then venv_python="$VENV/bin/python"; else venv_python="$PYTHON"; fi
if ! "$venv_python" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "dplusplus needs Python >= 3.11 (set PYTHON=/path/to/python3.11; $venv_python is not)" >&2
  exit 2
fi
PYVER="$("$venv_python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
LOCK="$ROOT/lock/py$PYVER$lock_suffix.txt"
if [ "$TIER" != latest ] && [ ! -f "$LOCK" ]; then
  locked=""
  for f in "$ROOT"/lock/py3.*.txt; do
    [ -e "$f" ] || continue
    case "$f" in *-plain.txt) ;; *) v="${f##*/py}"; locked="$locked ${v%.txt}" ;; esac
  done
  echo "no lock for Python $PYVER (locks for:${locked:- none}): make one with" \
       "'bash scripts/lock.sh $PYVER', or set PYTHON= to a Python that has one" >&2
  exit 2
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "creating virtual environment $VENV" >&2
  "$PYTHON" -m venv "$VENV"
fi
pip=("$VENV/bin/python" -m pip)
stamp="$VENV/.dplusplus-installed"

if [ "$TIER" = latest ]; then
  echo "upgrading $VENV to the newest releases that pyproject.toml allows" >&2
  rm -f "$stamp"
  "${pip[@]}" install -q --upgrade pip setuptools
  "${pip[@]}" install -q --upgrade --upgrade-strategy eager -e "$ROOT[$EXTRAS]"
  # What the next `scripts/lock.sh --upgrade` would move.
  "$VENV/bin/python" - "$ROOT/lock/py$PYVER.txt" >&2 <<'PY'
import re, sys
from importlib.metadata import distributions
from pathlib import Path

def norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()

lock = Path(sys.argv[1])
if not lock.is_file():
    print(f"--latest: no {lock.name} to compare with")
    sys.exit()
pins = [line.split(" ")[0].split("==") for line in lock.read_text().splitlines()
        if re.match(r"[A-Za-z0-9]", line)]
locked = {norm(name): version for name, version in pins}
latest = {norm(d.metadata["Name"]): d.version for d in distributions()}
latest.pop("dplusplus", None)
moved = [f"  {name}: {locked.get(name, '(not locked)')} -> {latest.get(name, '(not installed)')}"
         for name in sorted(locked.keys() | latest.keys()) if locked.get(name) != latest.get(name)]
if moved:
    print(f"--latest differs from lock/{lock.name} (package: locked -> latest):", *moved, sep="\n")
else:
    print(f"--latest: the same versions as lock/{lock.name}")
PY
else
  want="$TIER $(cat "$LOCK" "$ROOT/pyproject.toml" | sha256sum | cut -d' ' -f1)"
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "installing dplusplus and ${LOCK#"$ROOT"/} into $VENV" >&2
    rm -f "$stamp"
    # pip and setuptools first (hash-checked by the venv's own pip), so that the lock is
    # installed by the locked pip and any sdist in it is built by the locked setuptools.
    awk '/^[^ #]/ { keep = /^(pip|setuptools)==/ } keep' "$LOCK" > "$VENV/.dplusplus-build-lock.txt"
    "${pip[@]}" install -q --require-hashes --no-deps -r "$VENV/.dplusplus-build-lock.txt"
    "${pip[@]}" install -q --require-hashes --no-deps --no-build-isolation -r "$LOCK"
    unlocked="$("$VENV/bin/python" - "$LOCK" <<'PY'
import re, sys
from importlib.metadata import distributions

def norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()

locked = {norm(line.split("==")[0]) for line in open(sys.argv[1]) if re.match(r"[A-Za-z0-9]", line)}
print(" ".join(sorted({norm(d.metadata["Name"]) for d in distributions()} - locked - {"dplusplus"})))
PY
)"
    if [ -n "$unlocked" ]; then
      echo "removing what ${LOCK#"$ROOT"/} does not name: $unlocked" >&2
      # shellcheck disable=SC2086  # a list of package names
      "${pip[@]}" uninstall -q -y $unlocked
    fi
    "${pip[@]}" install -q --no-deps --no-build-isolation -e "$ROOT"
    "${pip[@]}" check >&2
    echo "$want" > "$stamp"
  fi
fi
