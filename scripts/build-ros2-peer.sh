#!/usr/bin/env bash
# Build the Fast DDS test peer (tests/ros2_peer) into build/ros2-peer/DISTRO/dpp_ros2_peer and
# print that path. Its DDS types come from rosbags' type store for DISTRO (scripts/ros2_idl.py
# writes ROS 2-style IDL, fastddsgen compiles it); nothing is rebuilt when nothing changed.
#
#   bash scripts/build-ros2-peer.sh [--distro jazzy|humble|...]   # default jazzy
#
# Needs cmake, a C++17 compiler, fastddsgen and Fast DDS 2.x (Debian: cmake g++ fastddsgen
# libfastrtps-dev, see scripts/_system.sh) and a Python with rosbags (DPP_PYTHON, else the
# repository's .venv, else python3). A missing one: one line on stderr, exit 3. A build that
# fails: its log's tail on stderr, exit 1. Bad arguments: exit 2.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DISTRO=jazzy
while [ $# -gt 0 ]; do
  case "$1" in
    --distro) [ $# -ge 2 ] || { echo "build-ros2-peer: --distro needs a value" >&2; exit 2; }
              DISTRO="$2"; shift 2 ;;
    --distro=*) DISTRO="${1#--distro=}"; shift ;;
    *) echo "build-ros2-peer: unknown argument '$1' (usage: build-ros2-peer.sh [--distro D])" >&2; exit 2 ;;
  esac
done
case "$DISTRO" in
  *[!a-z]* | "") echo "build-ros2-peer: --distro is a ROS 2 distribution name, not '$DISTRO'" >&2; exit 2 ;;
esac

missing() { echo "build-ros2-peer: $1 is missing (Debian: apt-get install $2)" >&2; exit 3; }
command -v cmake >/dev/null 2>&1 || missing cmake cmake
command -v "${CXX:-c++}" >/dev/null 2>&1 || missing "a C++ compiler (${CXX:-c++})" g++
command -v fastddsgen >/dev/null 2>&1 || missing fastddsgen fastddsgen
found=""
for d in ${fastrtps_DIR:-} /usr/lib/*/cmake/fastrtps /usr/lib/cmake/fastrtps /usr/local/lib/cmake/fastrtps \
         /usr/local/lib/*/cmake/fastrtps /usr/share/fastrtps/cmake; do
  [ -f "$d/fastrtps-config.cmake" ] && found="$d" && break
done
[ -n "$found" ] || missing "Fast DDS (fastrtps-config.cmake)" libfastrtps-dev
PY="${DPP_PYTHON:-}"
if [ -z "$PY" ]; then
  if [ -x "$ROOT/.venv/bin/python" ]; then PY="$ROOT/.venv/bin/python"; else PY=python3; fi
fi
"$PY" -c "import rosbags.typesys" >/dev/null 2>&1 \
  || { echo "build-ros2-peer: rosbags is missing for $PY (the record extra; or set DPP_PYTHON)" >&2; exit 3; }

OUT="$ROOT/build/ros2-peer/$DISTRO"
mkdir -p "$OUT"
# One build at a time in this folder (two test runs may start it together).
exec 9>"$OUT/.lock"
flock 9
"$PY" "$ROOT/scripts/ros2_idl.py" --distro "$DISTRO" "$OUT/ros2_msgs.idl"
log="$OUT/build.log"
: >"$log"
if [ ! -f "$OUT/CMakeCache.txt" ]; then
  cmake -S "$ROOT/tests/ros2_peer" -B "$OUT" -DDPP_IDL="$OUT/ros2_msgs.idl" >"$log" 2>&1 \
    || { tail -n 30 "$log" >&2; echo "build-ros2-peer: cmake failed (log: $log)" >&2; exit 1; }
fi
cmake --build "$OUT" -j "${DPP_JOBS:-2}" >>"$log" 2>&1 \
  || { tail -n 30 "$log" >&2; echo "build-ros2-peer: build failed (log: $log)" >&2; exit 1; }
echo "$OUT/dpp_ros2_peer"
