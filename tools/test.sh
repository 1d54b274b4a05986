#!/usr/bin/env bash
# All tests, in two lanes. The quick lane (a few minutes) fails first on what most changes break:
# the build, the C unit tests (CMake preset "dev", ctest), the Python tests that need neither a
# whole closed-loop scenario nor a vcan (pytest -m "not slow and not vcan"; they load the C core
# that `pip install -e .` builds, rebuilt here so it is never stale) and the formatters, linters
# and type checker. The full lane: the C tests on Cortex-M4F under QEMU, the slow and vcan tests,
# the coverage gate, static analysis, sanitizers and fuzzers.
#   tools/test.sh              # both lanes
#   tools/test.sh --quick      # the quick lane only
# Other arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || tools/setup.sh
quick_only=0
if [ "${1:-}" = --quick ]; then quick_only=1; shift; fi

echo "== quick lane: C unit tests (ctest, preset dev)"
cmake --preset dev >/dev/null
cmake --build --preset dev
ctest --preset dev

echo "== quick lane: Python tests without the slow and vcan ones (pytest)"
.venv/bin/python -m pip install -q --no-deps --no-build-isolation -e .
.venv/bin/python -m pytest -m "not slow and not vcan" "$@"

echo "== quick lane: formatting, Python lint and types (tools/lint.sh format, python)"
tools/lint.sh format
tools/lint.sh python
if [ "$quick_only" = 1 ]; then
  echo "quick lane: all passed"
  exit 0
fi

echo "== full lane: the C tests on Cortex-M4F under QEMU (ctest, preset cortex-m4f)"
cmake --preset cortex-m4f >/dev/null
cmake --build --preset cortex-m4f
ctest --preset cortex-m4f

echo "== full lane: the slow and vcan Python tests (pytest)"
.venv/bin/python -m pytest -m "slow or vcan" --durations=15 "$@"  # the slowest named: the CI budget is 20 minutes

echo "== full lane: branch coverage of firmware/core and firmware/drive (gate)"
tools/coverage.sh

echo "== full lane: static analysis, sanitizers, fuzzers (docs/safety.md)"
tools/lint.sh cppcheck
tools/lint.sh clang-tidy
tools/sanitize.sh
tools/fuzz.sh "${FJ_FUZZ_SECONDS:-20}"

# The timing bars of issues 4 and 5 (real-time lateness against the platform's floor) are measured
# by `flexjoint hil-bench` on demand: they measure the machine of the moment, gate nothing, and a
# 20 s run costs over a minute of CI; tests/python/test_hil.py runs the command for 3 s.
