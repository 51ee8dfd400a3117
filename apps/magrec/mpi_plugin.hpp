// The interface between `magrec batch` and its optional MPI plugin (libmagrec_mpi.so, built from
// apps/magrec-mpi/ when Open MPI's development files are present). The plain `magrec` program
// never links MPI, so it runs where MPI is not installed; when it was started by mpirun with
// more than one rank (mpi_world_size_from_environment() > 1) it loads the plugin with dlopen
// and the plugin distributes the sessions over the ranks, then (with --joint) the joint fit's
// per-session integrations: rank 0 runs the fit and the other ranks, still inside the plugin,
// integrate the sessions they own at the points rank 0 sends (joint_predictor.hpp).
//
// Life of MPI: magrec_mpi_run_batch initialises it; ranks 1..R-1 return from it only when rank 0
// has called magrec_mpi_finish (after the joint fit, if any), and finalise MPI themselves; rank 0
// returns with MPI up and must call finish_mpi() on every way out (MpiFinishGuard).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "magrec/estimate/joint_predictor.hpp"
#include "magrec/pipeline/batch.hpp"
#include "magrec/pipeline/batch_joint.hpp"

namespace magrec::cli {

// What the plugin reports back.
struct MpiBatchRun {
  int rank = 0, size = 1;
  std::vector<BatchSessionResult> results;  // filled on rank 0 only, in manifest order
  std::string error;                        // non-empty when the plugin could not run
};

// The plugin's entry points (extern "C", looked up by name; a plugin without all three is refused).
// The batch: MPI_Init, the sessions over the ranks; on ranks 1..R-1 then serving the joint fit
// until rank 0 finishes, and MPI_Finalize.
using MpiRunBatchFunction = void (*)(const BatchManifest* manifest, const BatchOptions* options,
                                     const std::function<void(const BatchSessionResult&)>* on_done, MpiBatchRun* run);
inline constexpr const char* kMpiRunBatchSymbol = "magrec_mpi_run_batch";
// Rank 0, before the joint fit: sends `results` and `shared` to the other ranks, which build the
// same sessions (batch_joint_sessions() with their own manifest and options) and check them
// against `sessions`; returns the predictor that spreads each evaluation over the ranks (its
// destruction releases them). Null with one rank.
using MpiJointPredictorFunction = void (*)(const std::vector<BatchSessionResult>* results, const std::string* shared,
                                           const std::vector<JointSession>* sessions,
                                           std::shared_ptr<JointSessionPredictor>* predictor);
inline constexpr const char* kMpiJointPredictorSymbol = "magrec_mpi_joint_predictor";
// Rank 0, at the end: tells the other ranks to finish, and finalises MPI.
using MpiFinishFunction = void (*)();
inline constexpr const char* kMpiFinishSymbol = "magrec_mpi_finish";

// The number of ranks mpirun (Open MPI, MPICH/Hydra, PMIx) announced in the environment; 1 when
// the program was not started by mpirun.
int mpi_world_size_from_environment();
// This process's rank as mpirun announced it (0 when not started by mpirun).
int mpi_rank_from_environment();

// Loads the plugin and runs the batch through it. Throws ExternalToolError when the program was
// started by mpirun but no plugin can be loaded. On rank 0, MPI is then up until finish_mpi().
MpiBatchRun run_batch_over_mpi(const BatchManifest& manifest, const BatchOptions& options,
                               const std::function<void(const BatchSessionResult&)>& on_done);

// Rank 0 after run_batch_over_mpi(): the predictor factory for run_batch_joint_fit() that spreads
// the joint fit's sessions over the ranks.
JointPredictorFactory joint_predictor_over_mpi(const std::vector<BatchSessionResult>& results,
                                               const std::string& shared);

// Rank 0 after the joint fit: what its integrations did where (the predictor's summary); then
// releases the other ranks from the joint fit. Empty without one.
std::string mpi_joint_summary();

// Rank 0: releases the other ranks and finalises MPI; does nothing when the plugin was not run or
// has finished already.
void finish_mpi();

// finish_mpi() when it goes out of scope (rank 0's every way out of `magrec batch`).
struct MpiFinishGuard {
  MpiFinishGuard() = default;
  MpiFinishGuard(const MpiFinishGuard&) = delete;
  MpiFinishGuard& operator=(const MpiFinishGuard&) = delete;
  ~MpiFinishGuard() { finish_mpi(); }
};

}  // namespace magrec::cli
