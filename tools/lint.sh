#!/usr/bin/env bash
# Static analysis and formatting (docs/safety.md): cppcheck and clang-tidy over firmware/core,
# firmware/drive and firmware/protocol (not the ports, not the code generated into build/);
# clang-format over every C file; ruff (lint and format) and mypy --strict over the Python.
#
#   tools/lint.sh              # all of them; exit 1 on any finding
#   tools/lint.sh cppcheck     # one of them
#   tools/lint.sh clang-tidy
#   tools/lint.sh format       # clang-format --dry-run -Werror (.clang-format)
#   tools/lint.sh python       # ruff check, ruff format --check, mypy (pyproject.toml)
#
# cppcheck: --enable=warning,style,performance,portability --inline-suppr --error-exitcode=1, run
#   for a 64-bit host (unix64) and for a 32-bit target like the Cortex-M4F (unix32).
# clang-tidy: the check set of .clang-tidy (warnings are errors), with the compile commands of the
#   preset "dev" (configured here with -DCMAKE_EXPORT_COMPILE_COMMANDS=ON; the top-level
#   CMakeLists.txt is not changed for it).
# Exit status: 0 clean; 1 findings; 2 a tool is missing or the dev build cannot be configured.
set -uo pipefail
cd "$(dirname "$0")/.."

WHAT="${1:-all}"
SOURCES=(firmware/core firmware/drive firmware/protocol)
BUILD_DIR=build/dev

need() {
  command -v "$1" >/dev/null 2>&1 || { echo "lint: $1 not found (Debian: apt-get install $2)" >&2; exit 2; }
}

rc=0
PY=.venv/bin
if [ "$WHAT" = all ] || [ "$WHAT" = python ]; then
  [ -x "$PY/ruff" ] && [ -x "$PY/mypy" ] || { echo "lint: ruff or mypy missing (tools/setup.sh installs them)" >&2; exit 2; }
  PY_SOURCES=(emulator tests/python tools protocol/tools)
  echo "== $("$PY/ruff" --version) check: ${PY_SOURCES[*]}"
  "$PY/ruff" check "${PY_SOURCES[@]}" || { echo "lint: ruff has findings (above)"; rc=1; }
  echo "== ruff format --check"
  "$PY/ruff" format --check "${PY_SOURCES[@]}" || { echo "lint: ruff format would change the files above"; rc=1; }
  echo "== $("$PY/mypy" --version) --strict (pyproject.toml [tool.mypy])"
  "$PY/mypy" || { echo "lint: mypy has findings (above)"; rc=1; }
fi

if [ "$WHAT" = all ] || [ "$WHAT" = format ]; then
  need clang-format clang-format
  mapfile -t c_files < <(git ls-files '*.c' '*.h')
  echo "== $(clang-format --version | grep -o 'version [0-9.]*' | sed 's/^/clang-format /'): ${#c_files[@]} files (.clang-format)"
  clang-format --dry-run -Werror "${c_files[@]}" || { echo "lint: clang-format would change the files above"; rc=1; }
fi

if [ "$WHAT" = all ] || [ "$WHAT" = cppcheck ] || [ "$WHAT" = clang-tidy ]; then
  . tools/cantools-python.sh # FJ_PRESET_ARGS: a FJ_PYTHON with cantools
  echo "== compile commands (preset dev)"
  cmake --preset dev -DCMAKE_EXPORT_COMPILE_COMMANDS=ON "${FJ_PRESET_ARGS[@]}" >/dev/null || { echo "lint: configure failed"; exit 2; }
fi

if [ "$WHAT" = all ] || [ "$WHAT" = cppcheck ]; then
  need cppcheck cppcheck
  for platform in unix64 unix32; do
    echo "== cppcheck $(cppcheck --version | cut -d' ' -f2) ($platform): ${SOURCES[*]}"
    if ! cppcheck --enable=warning,style,performance,portability --inline-suppr --error-exitcode=1 \
         --std=c99 --platform="$platform" --quiet \
         -I firmware/core -I firmware/protocol -I firmware/drive \
         "${SOURCES[@]}" 2>&1; then
      echo "lint: cppcheck ($platform) has findings (above)"
      rc=1
    fi
  done
fi

if [ "$WHAT" = all ] || [ "$WHAT" = clang-tidy ]; then
  need clang-tidy clang-tidy
  files=()
  for d in "${SOURCES[@]}"; do
    files+=("$d"/*.c)
  done
  echo "== $(clang-tidy --version | grep -o 'LLVM version [0-9.]*' | head -n 1 | sed 's/LLVM/clang-tidy/'): ${#files[@]} files (.clang-tidy)"
  # --quiet drops the count of suppressed warnings; -Wno-unknown-warning-option lets clang accept
  # gcc-only warning flags, should the dev build ever get one.
  clang-tidy -p "$BUILD_DIR" --quiet --extra-arg=-Wno-unknown-warning-option "${files[@]}" 2>&1 \
    | grep -v ' warnings\{0,1\} generated\.$'
  if [ "${PIPESTATUS[0]}" -ne 0 ]; then
    echo "lint: clang-tidy has findings (above)"
    rc=1
  fi
fi

if [ "$rc" -eq 0 ]; then
  echo "lint: clean"
fi
exit "$rc"
