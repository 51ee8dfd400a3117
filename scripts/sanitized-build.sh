#!/usr/bin/env bash
# Configures and builds the sanitizer tree shared by the CI's sanitizer and fuzzing jobs: clang,
# -O2 with line tables, AddressSanitizer + UndefinedBehaviorSanitizer on everything (UBSan does
# not recover), the library instrumented for libFuzzer's coverage and the harnesses of fuzz/
# built beside the tests. One tree serves both jobs, so CI compiles the library once for them.
# Usage: scripts/sanitized-build.sh [TARGET...]   (env: SANITIZE_BUILD (build-asan), JOBS)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${SANITIZE_BUILD:-build-asan}
JOBS=${JOBS:-$(nproc)}
# -O2: at -O1 the Eigen-heavy dynamics run ~10x slower under ASan than at -O2 (measured), which
# the 30-minute CI budget cannot afford; -gline-tables-only keeps file:line in the reports.
# Unity build as in the Makefile (sources compiled 8 at a time; those with their own flags, the
# parsers instrumented for coverage, alone).
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_UNITY_BUILD=ON \
  "-DCMAKE_CXX_FLAGS_DEBUG=-O2 -gline-tables-only" -DMAGREC_SANITIZE=ON -DMAGREC_BUILD_FUZZ=ON \
  -DMAGREC_BUILD_BENCH=OFF >/dev/null
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$BUILD" -j "$JOBS" "${targets[@]}"
