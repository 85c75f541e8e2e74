# Sourced by scripts/test.sh: the Debian packages that the firmware, rendering, browser and
# ROS 2 tests need (avr-gcc and simavr, Mesa's EGL, Chromium, Fast DDS with fastddsgen, cmake
# and g++ for the ROS 2 test peer), installed when missing and this user may (root, or sudo
# without a password).
SYSTEM_PACKAGES=(gcc-avr avr-libc simavr libsimavr-dev libsimavrparts1 arduino-core-avr
                 chromium libegl1 libegl-mesa0 libgl1-mesa-dri
                 libfastrtps-dev fastddsgen cmake g++)
missing=()
if command -v dpkg-query >/dev/null 2>&1; then
  for p in "${SYSTEM_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
fi
if [ "${#missing[@]}" -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then SUDO=(); elif sudo -n true 2>/dev/null; then SUDO=(sudo -n); else SUDO=(none); fi
  if [ "${SUDO[*]-}" != none ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing Debian packages: ${missing[*]}" >&2
    "${SUDO[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -qq --no-install-recommends \
      "${missing[@]}" >&2
  else
    if [ -n "${CI:-}" ]; then
      echo "error: Debian packages missing (${missing[*]}) and cannot be installed here" >&2
      exit 1
    fi
    echo "warning: Debian packages missing (${missing[*]}); the tests that need them are skipped" >&2
  fi
fi
