#!/usr/bin/env bash
# The libFuzzer targets of tests/fuzz (docs/safety.md): build the preset "fuzz" (clang,
# -fsanitize=fuzzer,address,undefined), replay every committed regression input and seed, then fuzz
# each target for SECONDS from a copy of its seed corpus (the repository is never written).
#
#   tools/fuzz.sh            # 60 s per target
#   tools/fuzz.sh 20         # CI: 20 s per target, FJ_FUZZ_JOBS (default: one per CPU) at a time
#   FJ_FUZZ_TARGETS="fuzz_drive" tools/fuzz.sh 300
#
# Exit status: 0 when nothing crashed; 1 when an input crashed or broke an invariant (the input is
# in build/fuzz/artifacts/: copy it to tests/fuzz/regressions/<target>/ with a telling name, it is
# replayed first from then on, and by `ctest --preset asan`); 2 when the build failed.
set -euo pipefail
cd "$(dirname "$0")/.."

SECS="${1:-60}"
case "$SECS" in ''|*[!0-9]*) echo "usage: tools/fuzz.sh [SECONDS per target]" >&2; exit 2 ;; esac
read -r -a TARGETS <<<"${FJ_FUZZ_TARGETS:-fuzz_proto_decode fuzz_drive fuzz_params fuzz_linux_port fuzz_linux_args fuzz_g4_can}"
BUILD_DIR=build/fuzz

if ! command -v clang >/dev/null 2>&1; then
  echo "fuzz: clang not found (Debian: apt-get install clang libclang-rt-14-dev)" >&2
  exit 2
fi

. tools/cantools-python.sh # FJ_PRESET_ARGS: a FJ_PYTHON with cantools

echo "== configure and build (preset fuzz)"
cmake --preset fuzz "${FJ_PRESET_ARGS[@]}" >/dev/null || { echo "fuzz: configure failed"; exit 2; }
cmake --build --preset fuzz --target "${TARGETS[@]}" || { echo "fuzz: build failed (libFuzzer needs libclang-rt-14-dev)"; exit 2; }

WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
ARTIFACTS="$BUILD_DIR/artifacts"
LOGS="$BUILD_DIR/logs"
mkdir -p "$ARTIFACTS" "$LOGS"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# One target: replay its committed inputs, then fuzz it; its lines go to $LOGS/$t.summary, its exit
# status says whether it failed. Targets run FJ_FUZZ_JOBS at a time (default: one per CPU), each on
# a core of its own for its SECONDS.
fuzz_one() {
  local t="$1" exe="$BUILD_DIR/$1" broken=0 f
  shopt -s nullglob
  local regressions=(tests/fuzz/regressions/"$t"/*) seeds=(tests/fuzz/corpus/"$t"/*)
  shopt -u nullglob
  echo "== $t: replay ${#regressions[@]} regression inputs (tests/fuzz/regressions/$t) and ${#seeds[@]} seeds"
  : >"$LOGS/$t.replay.log"
  for f in "${regressions[@]}"; do # one by one, so that every failing regression is named
    if ! "$exe" "$f" >"$LOGS/$t.one.log" 2>&1; then
      echo "   FAIL $f: $(grep -E -m 1 "invariant violated|runtime error|ERROR: AddressSanitizer" "$LOGS/$t.one.log")"
      broken=1
    fi
    cat "$LOGS/$t.one.log" >>"$LOGS/$t.replay.log"
  done
  if [ "${#seeds[@]}" -gt 0 ] && ! "$exe" "${seeds[@]}" >>"$LOGS/$t.replay.log" 2>&1; then
    grep -E "Running:|invariant violated|runtime error|ERROR:" "$LOGS/$t.replay.log" | tail -n 4 || true
    broken=1
  fi
  if [ "$broken" -ne 0 ]; then
    echo "fuzz: FAIL, $t crashes on a committed input (log: $LOGS/$t.replay.log); not fuzzed"
    return 1
  fi
  echo "== $t: fuzz for ${SECS} s"
  mkdir -p "$WORK/$t"
  [ -d "tests/fuzz/corpus/$t" ] && cp tests/fuzz/corpus/"$t"/* "$WORK/$t"/ 2>/dev/null || true
  if "$exe" -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 \
       -artifact_prefix="$ARTIFACTS/$t-" "$WORK/$t" >"$LOGS/$t.log" 2>&1; then
    local runs cov
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$LOGS/$t.log")
    cov=$(grep -Eo 'cov: [0-9]+ ft: [0-9]+' "$LOGS/$t.log" | tail -n 1)
    echo "   ok: ${runs:-?} runs, ${cov:-?}, corpus $(ls "$WORK/$t" | wc -l) inputs"
  else
    grep -E "invariant violated|runtime error|ERROR:|SUMMARY|Test unit written" "$LOGS/$t.log" | tail -n 8 || true
    echo "fuzz: FAIL, $t crashed (log: $LOGS/$t.log; input: $ARTIFACTS/$t-*)"
    return 1
  fi
}

JOBS="${FJ_FUZZ_JOBS:-$(nproc)}"
declare -A pid_of=()
for t in "${TARGETS[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done
  fuzz_one "$t" >"$LOGS/$t.summary" 2>&1 &
  pid_of[$t]=$!
done
failed=()
for t in "${TARGETS[@]}"; do # in order, whatever order they finished in
  if ! wait "${pid_of[$t]}"; then
    failed+=("$t")
  fi
  cat "$LOGS/$t.summary"
done

if [ "${#failed[@]}" -gt 0 ]; then
  echo "fuzz: FAIL: ${failed[*]}"
  exit 1
fi
echo "fuzz: ok, ${#TARGETS[@]} targets, ${SECS} s each, no crash"
