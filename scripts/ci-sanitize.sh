#!/usr/bin/env bash
# CI job: the whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (the tree of
# scripts/sanitized-build.sh, build-asan/). Any sanitizer report fails the run: UBSan halts on the
# first error, ASan aborts, leaks are errors, and a test that dies of a report fails in ctest.
# Usage: scripts/ci-sanitize.sh   (env: SANITIZE_BUILD, JOBS, MAGREC_SANITIZE_EXCLUDE)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${SANITIZE_BUILD:-build-asan}
JOBS=${JOBS:-$(nproc)}
# Every test runs under the sanitizers except the global searches over whole sessions: the
# recovery sessions and the two global-search tests on the 214-min / 25-min examples. Under
# ASan + UBSan they run 10-20x slower than in Release: 1258 s of test time for these 19 (10.5 min
# on 2 cores) against 111 s for the other 229 (measured, docs/validation.md), more than the
# 30-minute CI budget holds with the rest. Their
# code runs under the sanitizers all the same in FitCli.OutputsAreByteIdenticalWhateverTheNumberOfThreads
# (two global searches through the CLI on 35 min of the example) and in the search stages' own
# tests. MAGREC_SANITIZE_EXCLUDE= (empty) runs the whole suite.
EXCLUDE=${MAGREC_SANITIZE_EXCLUDE-'^Sessions/Recovery\.|^Recovery\.GlobalSearchFromNoPrior$|^GlobalSearch\.BitIdenticalWhateverTheNumberOfThreads$'}

start=$(date +%s)
SANITIZE_BUILD="$BUILD" JOBS="$JOBS" bash scripts/sanitized-build.sh
built=$(date +%s)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
args=(--output-on-failure -j "$JOBS" --timeout 900)
if [ -n "$EXCLUDE" ]; then args+=(-E "$EXCLUDE"); fi
(cd "$BUILD" && ctest "${args[@]}")
done_at=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((done_at - built)) s"
