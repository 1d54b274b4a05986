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

echo "== the timing bars of issues 4 and 5 over vcan, beside the platform's floor (reported, not a gate:"
echo "   they measure this machine now; the functional tests above gate)"
rc=0
.venv/bin/flexjoint hil-bench --no-progress --out out/hil-bench || rc=$?
case "$rc" in
  0) ;;
  3) echo "hil-bench: a bar is not met on this machine now (the table above says which, its floor why)" ;;
  *) echo "hil-bench failed (exit $rc)"; exit "$rc" ;;
esac
