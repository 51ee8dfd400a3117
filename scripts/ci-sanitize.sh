#!/usr/bin/env bash
# CI job: builds magrec with AddressSanitizer + UndefinedBehaviorSanitizer (GCC, RelWithDebInfo,
# build dir build-asan, the same configuration as `make sanitize`) and runs the test suite under
# them. Any sanitizer report fails the run (UBSan does not recover; ASan aborts; leaks are errors).
# Usage: scripts/ci-sanitize.sh   (env: JOBS, MAGREC_SANITIZE_EXCLUDE = a ctest -E regex)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${SANITIZE_BUILD:-build-asan}
JOBS=${JOBS:-$(nproc)}
# Tests excluded under the sanitizers: only repetitions of an already-run check at scale (see
# docs/validation-reliability.md). Empty = the whole suite.
EXCLUDE=${MAGREC_SANITIZE_EXCLUDE-}

start=$(date +%s)
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMAGREC_SANITIZE=ON -DMAGREC_BUILD_BENCH=OFF >/dev/null
cmake --build "$BUILD" -j "$JOBS"
built=$(date +%s)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
args=(--output-on-failure -j "$JOBS" --timeout 600)
if [ -n "$EXCLUDE" ]; then args+=(-E "$EXCLUDE"); fi
(cd "$BUILD" && ctest "${args[@]}")
done_at=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((done_at - built)) s"
