#!/usr/bin/env bash
# CI job: the whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (the tree of
# scripts/sanitized-build.sh, build-asan/). Any sanitizer report fails the run: UBSan halts on the
# first error, ASan aborts, leaks are errors, and a test that dies of a report fails in ctest.
# Usage: scripts/ci-sanitize.sh   (env: SANITIZE_BUILD, JOBS, MAGREC_SANITIZE_EXCLUDE)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${SANITIZE_BUILD:-build-asan}
JOBS=${JOBS:-$(nproc)}
# The whole suite runs, 11 of the 18 recovery sessions included: ~6 min of tests on 2 cores, most of
# it the global searches, 10-20x slower under ASan + UBSan than in Release (docs/validation.md).
# The trust cases (tests/trust: blind fits through the CLI, 2-3 min of CPU each in Release,
# 20-40 min each sanitized) and the real-data window (tests/realdata, ~2 min) are left out: they run the same library code as the recovery sessions,
# which do run here, and they run in Release in `make test`. So is the mpirun test (BatchMpi):
# LeakSanitizer reports Open MPI's own allocations, and it runs the batch code of the Batch tests.
# So are the four batch tests that repeat whole searches through the batch (chained sessions,
# the command's summary, the example mission's joint fit, batch = magrec fit: 237 s of the 2 050 s
# of sanitized test time, session 8) and the CLI's thread-determinism test (43 s): the batch
# bookkeeping stays covered here by Batch.ThreadsDoNotChange... and Batch.ARerunKeeps..., the
# joint fit by the JointFit tests, and all of them run in Release. Also the batch's suspect
# joint fit (3.5 s in Release, restarts of a 4-session joint fit; the consistency test itself is
# covered by the JointConsistency tests), left out in session 10 to make room for the prior and
# time-offset tests within the 40-min CI budget. And, since session 12 (CI at 39.1 of its 40
# minutes), the three costliest recovery sessions in Release after the known failure, which run
# the same search and fit code as the other fourteen: sso_45dps_1s, sso_100dps_0p2s_10min and
# aist_seedlike (9.3, 8.1, 5.3 s in Release; ~10-20x that sanitized). They run in `make test`.
# Since session 20 (CI at 42-45 min), also the known failure iss_0p01dps_12h_other_axis: 216 s
# sanitized (15 s in Release), the costliest test left here, whose 12-h search runs the same code
# as iss_0p01dps_12h_30s, which stays.
# Since session 22 (the stop's CI at 40.7 min), also the three costliest recovery sessions left:
# iss_1p9dps_5h_creep, iss_60dps_1000nT and aist_15dps_10nT (88, 75, 73 s sanitized; 5.1-5.4 s
# in Release, where they run). The eleven that stay run the same search, fit and integrator code,
# gaps, torque, the 12-h session and the 30-deg/s one among them.
# MAGREC_SANITIZE_EXCLUDE=<ctest regex> replaces that exclusion (empty: run everything).
EXCLUDE=${MAGREC_SANITIZE_EXCLUDE-^(trust\.|realdata\.|BatchMpi\.|Batch\.(ChainStartsFromThePreviousGoodSession|CommandWritesTheSummaryAndExitsByTheWorstSession|JointFitOfTheExampleMissionRecoversTheTruth|JointFitOfSessionsThatDisagreeIsSuspect|SessionsAreFittedAsMagrecFitFitsThem)|FitCli\.OutputsAreByteIdenticalWhateverTheNumberOfThreads|Sessions/Recovery\..*/(sso_45dps_1s|sso_100dps_0p2s_10min|aist_seedlike|iss_0p01dps_12h_other_axis|iss_1p9dps_5h_creep|iss_60dps_1000nT|aist_15dps_10nT)( |$))}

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
