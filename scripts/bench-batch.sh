#!/usr/bin/env bash
# A BENCHMARK, not a test: the throughput of `magrec batch` (threads, MPI ranks) and of its joint
# fit against K, on a generated mission (docs/performance.md "magrec batch: threads and MPI
# ranks"). Prints a markdown table: wall seconds, sessions per minute, and the load average
# before each run, with the machine (nproc, CPU model) above it. Run it on an idle machine.
#
#   scripts/bench-batch.sh                 # 40 sessions: takes a while (tens of minutes on 2 cores)
#   SESSIONS=6 scripts/bench-batch.sh      # a small run, to check the script
#
# Environment: SESSIONS (default 40), MAGREC (default build/bin/magrec), MPIRUN (default mpirun;
# the MPI rows are left out without it or without build/bin/libmagrec_mpi.so), RANKS (default
# "1 2 3"), JOINT_K (default "5 10 20 40", capped at SESSIONS), JOINT (the shared parameters,
# default lambda,mu,gamma,alpha,beta), WORK (default: a new temporary directory, kept).
# (a) SESSIONS sequential `magrec fit` runs (default threads, --no-plot), (b) `magrec batch
# --threads 1` and `--threads 2`, (c) `mpirun --oversubscribe -np R magrec batch`, (d) the joint
# fit of the first K sessions, resumed from (b)'s fits so that only the joint fit runs (its wall
# time includes rebuilding the sessions and, with MPI, starting the ranks): --threads 2 against
# -np 3. Every batch uses --no-plot. `mpirun -np 1` is the threaded batch (default --threads 2)
# plus mpirun's start: with one rank magrec does not load the MPI plugin.
set -euo pipefail

cd "$(dirname "$0")/.."
SESSIONS=${SESSIONS:-40}
MAGREC=${MAGREC:-build/bin/magrec}
MPIRUN=${MPIRUN:-mpirun}
RANKS=${RANKS:-1 2 3}
JOINT_K=${JOINT_K:-5 10 20 40}
JOINT=${JOINT:-lambda,mu,gamma,alpha,beta}
WORK=${WORK:-$(mktemp -d /tmp/magrec-bench-batch.XXXXXX)}
MAGREC=$(realpath "$MAGREC")
mkdir -p "$WORK"

have_mpi=1
if ! command -v "$MPIRUN" >/dev/null 2>&1 || [ ! -f "$(dirname "$MAGREC")/libmagrec_mpi.so" ]; then
  have_mpi=0
  echo "note: no $MPIRUN or no libmagrec_mpi.so beside $MAGREC: the MPI rows are left out" >&2
fi
# Root may run mpirun only when told so.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

ROWS=()
# run NAME SESSIONS_DONE COMMAND...: times COMMAND (its output in $WORK/logs), adds a table row.
run() {
  local name=$1 count=$2
  shift 2
  local load start end wall rate status=0
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  mkdir -p "$WORK/logs"
  start=$(date +%s.%N)
  "$@" >"$WORK/logs/${#ROWS[@]}.log" 2>&1 || status=$?
  end=$(date +%s.%N)
  wall=$(awk -v s="$start" -v e="$end" 'BEGIN { printf "%.3f", e - s }')
  rate=$(awk -v w="$wall" -v n="$count" 'BEGIN { printf "%.3f", 60 * n / w }')
  local note=""
  # Exit 4 (some session suspect) still measures the work; anything else is a failure.
  if [ "$status" -ne 0 ] && [ "$status" -ne 4 ]; then note=" (exit $status: see $WORK/logs/${#ROWS[@]}.log)"; fi
  ROWS+=("$(printf '| %s%s | %d | %.1f | %.1f | %s |' "$name" "$note" "$count" "$wall" "$rate" "$load")")
  echo "done: $name: $(printf '%.1f' "$wall") s" >&2
}

echo "generating a mission of $SESSIONS sessions in $WORK/mission" >&2
"$MAGREC" simulate --mission examples/mission/case.toml --sessions "$SESSIONS" --out "$WORK/mission" >/dev/null
MANIFEST=$WORK/mission/manifest.toml

# The first K sessions of the manifest, beside it (its paths are relative to it).
first_sessions() {
  awk -v k="$1" '/^\[\[session\]\]/ { n++ } n <= k { print }' "$MANIFEST" >"$WORK/mission/first-$1.toml"
  echo "$WORK/mission/first-$1.toml"
}

# (a) one `magrec fit` after another, as the manifest describes each session.
sequential_fits() {
  local id meas tle from to
  while read -r id meas tle from to; do
    "$MAGREC" fit --measurements "$WORK/mission/$meas" --tle "$WORK/mission/$tle" --from "$from" --to "$to" \
      --no-plot --out "$WORK/fit/$id" || [ $? -eq 4 ]
  done < <(awk -F' = ' '{ gsub(/"/, "", $2) }
    /^id / { id = $2 } /^measurements / { m = $2 } /^tle / { t = $2 } /^from / { f = $2 }
    /^to / { print id, m, t, f, $2 }' "$MANIFEST")
}
run "$SESSIONS × \`magrec fit\` one after another" "$SESSIONS" sequential_fits
run "\`magrec batch --threads 1\`" "$SESSIONS" "$MAGREC" batch "$MANIFEST" --no-plot --threads 1 --out "$WORK/batch-t1"
run "\`magrec batch --threads 2\`" "$SESSIONS" "$MAGREC" batch "$MANIFEST" --no-plot --threads 2 --out "$WORK/batch-t2"
if [ "$have_mpi" -eq 1 ]; then
  for r in $RANKS; do
    run "\`mpirun -np $r magrec batch\`" "$SESSIONS" "$MPIRUN" --oversubscribe -np "$r" "$MAGREC" batch "$MANIFEST" \
      --no-plot --out "$WORK/batch-np$r"
  done
fi
for k in $JOINT_K; do
  [ "$k" -le "$SESSIONS" ] || continue
  m=$(first_sessions "$k")
  rm -rf "$WORK/joint-$k-t2" "$WORK/joint-$k-np3"
  cp -r "$WORK/batch-t2" "$WORK/joint-$k-t2"
  rm -f "$WORK/joint-$k-t2/joint.json"
  run "joint fit of K = $k, \`--threads 2\`" "$k" "$MAGREC" batch "$m" --no-plot --threads 2 --joint "$JOINT" \
    --out "$WORK/joint-$k-t2"
  if [ "$have_mpi" -eq 1 ]; then
    cp -r "$WORK/batch-t2" "$WORK/joint-$k-np3"
    rm -f "$WORK/joint-$k-np3/joint.json"
    run "joint fit of K = $k, \`mpirun -np 3\`" "$k" "$MPIRUN" --oversubscribe -np 3 "$MAGREC" batch "$m" --no-plot \
      --joint "$JOINT" --out "$WORK/joint-$k-np3"
    if ! cmp -s "$WORK/joint-$k-t2/joint.json" "$WORK/joint-$k-np3/joint.json"; then
      echo "warning: K = $k: joint.json differs between --threads 2 and -np 3" >&2
    fi
  fi
done

cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
echo
echo "Machine: $(nproc) cores, ${cpu:-unknown CPU}; $(date -u +%Y-%m-%d); $SESSIONS simulated sessions"
echo "(examples/mission/case.toml), --no-plot. Load average (1, 5, 15 min) taken before each run."
echo
echo "| run | sessions | wall [s] | sessions/min | load before |"
echo "|---|---|---|---|---|"
printf '%s\n' "${ROWS[@]}"
echo
echo "(work directory: $WORK)"
