#!/usr/bin/env bash
# All C tests under AddressSanitizer and UndefinedBehaviorSanitizer (docs/safety.md): preset "asan"
# (clang, -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all), which also
# replays the fuzz targets' seed corpora and regression inputs (tests/fuzz) once each.
#
#   tools/sanitize.sh                  # configure, build, ctest --preset asan
#   tools/sanitize.sh -R test_drive    # extra arguments go to ctest
#
# Exit status: 0 when every test passed; 1 when a test failed or a sanitizer reported (any report
# aborts the test); 2 when the build failed.
set -uo pipefail
cd "$(dirname "$0")/.."

if ! command -v clang >/dev/null 2>&1; then
  echo "sanitize: clang not found (Debian: apt-get install clang libclang-rt-14-dev)" >&2
  exit 2
fi

. tools/cantools-python.sh # FJ_PRESET_ARGS: a FJ_PYTHON with cantools

echo "== configure and build (preset asan)"
cmake --preset asan "${FJ_PRESET_ARGS[@]}" >/dev/null || { echo "sanitize: configure failed"; exit 2; }
cmake --build --preset asan || { echo "sanitize: build failed"; exit 2; }

echo "== tests (ctest --preset asan)"
if ! ctest --preset asan "$@"; then
  echo "sanitize: FAIL (a test failed or a sanitizer reported; see above)"
  exit 1
fi
echo "sanitize: ok, every C test passed under ASan and UBSan"
