#!/usr/bin/env bash
# One-time (and idempotent) setup on Debian/Ubuntu: system packages, a virtualenv in .venv, and the
# Python package with its C core (`pip install -e .` builds firmware/core with CMake).
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config python3-venv python3-dev  # host build, the Python bench, cmake --install consumers
  gcc-arm-none-eabi picolibc-arm-none-eabi qemu-system-arm     # Cortex-M4F build, tests under QEMU
  valgrind                                                     # callgrind counts (flexjoint bench)
  user-mode-linux kmod iproute2 can-utils util-linux           # vcan0 in a UML guest (docs/vcan.md)
  clang clang-tidy clang-format cppcheck libclang-rt-14-dev    # fuzzers, sanitizers, static analysis, formatting (docs/safety.md)
  libglib2.0-0 default-jdk-headless                            # lcm's runtime; javac, jar, jdeps for lcm-spy's types (docs/lcm.md)
  openocd stlink-tools                                         # the stm32g4 port's flashing commands (checked, not run: no board)
)

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

if command -v apt-get >/dev/null 2>&1; then
  missing=()
  for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ "${#missing[@]}" -gt 0 ]; then
    echo "setup: installing ${missing[*]}"
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
else
  echo "setup: no apt-get here; make sure a C compiler, cmake >= 3.20, ninja and python3 >= 3.10 are installed"
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
echo "setup: pip install -e '.[test]' (builds the C core)"
.venv/bin/python -m pip install -q -e '.[test]'
echo "setup: done. Activate with: . .venv/bin/activate"
