#!/usr/bin/env bash
# All tests: the C unit tests (CMake preset "dev", ctest) and the Python tests (pytest), which
# load the C core that `pip install -e .` builds (rebuilt here so it is never stale).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || tools/setup.sh

echo "== C unit tests (ctest)"
cmake --preset dev >/dev/null
cmake --build --preset dev
ctest --preset dev

echo "== the same C tests on Cortex-M4F under QEMU (ctest, preset cortex-m4f)"
cmake --preset cortex-m4f >/dev/null
cmake --build --preset cortex-m4f
ctest --preset cortex-m4f

echo "== Python tests (pytest)"
.venv/bin/python -m pip install -q --no-deps --no-build-isolation -e .
.venv/bin/python -m pytest "$@"

echo "== branch coverage of firmware/core and firmware/drive (gate)"
tools/coverage.sh

echo "== static analysis, sanitizers, fuzzers (docs/safety.md)"
tools/lint.sh
tools/sanitize.sh
tools/fuzz.sh "${FJ_FUZZ_SECONDS:-20}"
