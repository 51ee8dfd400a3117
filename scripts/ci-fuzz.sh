#!/usr/bin/env bash
# Builds the libFuzzer harnesses of fuzz/ with clang (ASan + UBSan, build dir build-asan) and runs
# each for a bounded time: scripts/ci-fuzz.sh [SECONDS_PER_HARNESS] [HARNESS...] (default 30 s, all).
# Each harness starts from its seed corpus fuzz/corpus/<name>/ (read only) plus the inputs it found
# before (build-asan/corpus/<name>/). Crashes go to build-asan/artifacts/<name>/; the script then
# fails. Turn a crash into a regression test: copy it to tests/data/fuzz-regressions/<name>/.
# JOBS harnesses run side by side (default: one per core; libFuzzer's run is single-threaded), so
# every harness gets its full time on a core of its own.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-30}
shift || true
HARNESSES=("$@")
if [ ${#HARNESSES[@]} -eq 0 ]; then
  HARNESSES=(tle measurements_csv measurement_fields gyro_csv session_case fit_config initial_json aem)
fi
BUILD=${FUZZ_BUILD:-build-asan}
JOBS=${JOBS:-$(nproc)}

# The harnesses live in the sanitizer tree (scripts/sanitized-build.sh); after
# scripts/ci-sanitize.sh this build is a no-op.
SANITIZE_BUILD="$BUILD" JOBS="$JOBS" bash scripts/sanitized-build.sh magrec_fuzz

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# One harness: its own log; its exit status in $BUILD/fuzz_<name>.status.
fuzz_one() {
  local name=$1 work="$BUILD/corpus/$1" artifacts="$BUILD/artifacts/$1/"
  mkdir -p "$work" "$artifacts"
  # -rss_limit_mb / -timeout: a parser that needs > 2 GB or > 10 s on one input is a finding too.
  local status=0
  "$BUILD/bin/fuzz_$name" "$work" "fuzz/corpus/$name" -max_total_time="$SECONDS_EACH" \
    -timeout=10 -rss_limit_mb=2048 -max_len=16384 -print_final_stats=1 \
    -artifact_prefix="$artifacts" >"$BUILD/fuzz_$name.log" 2>&1 || status=$?
  echo "$status" >"$BUILD/fuzz_$name.status"
}

echo "== fuzzing ${HARNESSES[*]}: ${SECONDS_EACH} s each, $JOBS at a time (logs $BUILD/fuzz_<name>.log)"
rm -f "$BUILD"/fuzz_*.status
running=0
for name in "${HARNESSES[@]}"; do
  if [ "$running" -ge "$JOBS" ]; then
    wait -n
    running=$((running - 1))
  fi
  fuzz_one "$name" &
  running=$((running + 1))
done
wait

failed=()
for name in "${HARNESSES[@]}"; do
  log="$BUILD/fuzz_$name.log"
  echo "== fuzz_$name:"
  if [ "$(cat "$BUILD/fuzz_$name.status" 2>/dev/null || echo missing)" != 0 ]; then
    failed+=("$name")
    grep -E "ERROR|SUMMARY|Test unit written|terminate called" "$log" | head -20 ||
      { echo "   (no crash report; the harness did not run to its end. Last lines of $log:)"; tail -5 "$log" 2>/dev/null || true; }
  fi
  grep -E "stat::number_of_executed_units|stat::average_exec_per_sec|stat::new_units_added" "$log" | sort -u | tr -s ' ' | tr '\n' ' ' || true
  echo
done
if [ ${#failed[@]} -ne 0 ]; then
  echo "fuzzing failed for: ${failed[*]} (crashing inputs, if any, under $BUILD/artifacts/; logs $BUILD/fuzz_<name>.log)" >&2
  exit 1
fi
echo "fuzzing: no crashes in ${HARNESSES[*]}"
