// run_batch(): every session of a manifest (io/batch_manifest.hpp) fitted as `magrec fit` would
// fit it (pipeline/session_fit.hpp), several at once on worker threads, each into its own
// directory, with a summary of all of them.
//
// Per session, OUT/<id>/ holds report.json, motion.csv, the figures and status.json (exit code as
// `magrec fit`'s: 0 good, 1 not converged, 2 bad input, 3 numerical failure, 4 suspect; the error
// text; how it was started; the wall time; the fingerprint of its inputs). The directory is built
// as OUT/.<id>.partial and renamed into place when complete, so an interrupted batch never leaves
// a half-written session. A rerun skips a session whose status.json has the same fingerprint
// (magrec version, the bytes of every input file, the session's options) and whose outputs exist;
// it redoes every other, failed ones included. A session that fails is recorded and never stops
// the others.
//
// Order and numbers do not depend on the number of threads: each session is fitted alone with
// the seed it would have in `magrec fit`. With `chain`, sessions run one after another in
// manifest order and a session starts from the previous one's report.json (its state carried
// over the gap) when that one was good and the gap is at most `chain_max_gap_s`; if the chained
// start ends suspect or not converged, the session is refitted from the global search.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "magrec/io/batch_manifest.hpp"
#include "magrec/io/fit_config.hpp"

namespace magrec {

struct BatchOptions {
  std::string out_dir;  // created if missing
  int threads = 2;      // sessions fitted at once (with `chain`: the global search's threads)
  bool chain = false;
  double chain_max_gap_s = 86400.0;  // from one session's last sample to the next one's first
  bool figures = true;               // fit.png, fit.pdf, correlation.png per session
  std::string fix;                   // replaces every session's fixed list when not empty (as --fix)
  // Asked before each session starts; true stops the batch there (sessions running finish).
  std::function<bool()> stop_requested;
};

struct BatchSessionResult {
  std::string id;
  int exit_code = 3;
  std::string error;      // the message when exit_code is 2 or 3 (or the verdict's reason for 1 and 4)
  std::string start;      // "global search", "initial file", "chained from <id>", ...
  double wall_s = 0.0;    // of this run (of the earlier run when resumed)
  bool resumed = false;   // outputs of an earlier run kept
  nlohmann::json report;  // report.json (null when the session failed before a fit)
};

// Runs every session; results in manifest order (a session not started because of a stop
// request has exit_code 3 and error "not run: the batch was interrupted").
std::vector<BatchSessionResult> run_batch(const BatchManifest& manifest, const BatchOptions& options,
                                          const std::function<void(const BatchSessionResult&)>& on_done = {});

// One session of the manifest (no chaining), with resumption, into OUT/<id>: what each worker
// of run_batch() and each MPI rank (apps/magrec/mpi_batch.cpp) runs. Never throws for the
// session's own failures (they are the result's exit_code and error).
BatchSessionResult run_batch_session(const BatchManifest& manifest, std::size_t index, const BatchOptions& options,
                                     int search_threads);

// The FitConfig a session of the manifest is fitted with: its FIT.toml, then the manifest's fix
// (or the batch's), seed and window.
FitConfig batch_session_config(const BatchManifestEntry& entry, const BatchOptions& options, int search_threads);

// The sessions in the order a pool should take them: the largest measurements file first.
std::vector<std::size_t> batch_order_longest_first(const BatchManifest& manifest);

// A result as JSON and back (to send it between MPI ranks).
nlohmann::json batch_result_to_json(const BatchSessionResult& r);
BatchSessionResult batch_result_from_json(const nlohmann::json& j);

// sessions.csv (docs/cli.md "magrec batch"): id, t1, span_s, N, the 8 model parameters with
// their σ (angles in rad, p in seed units), sigma_nT, noise_nT, verdict, exit_code, start,
// wall_s, error.
std::string format_sessions_csv(const std::vector<BatchSessionResult>& results);

}  // namespace magrec
