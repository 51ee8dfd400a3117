// The interface between `magrec batch` and its optional MPI plugin (libmagrec_mpi.so, built from
// apps/magrec-mpi/ when Open MPI's development files are present). The plain `magrec` program
// never links MPI, so it runs where MPI is not installed; when it was started by mpirun with
// more than one rank (mpi_world_size_from_environment() > 1) it loads the plugin with dlopen
// and the plugin distributes the sessions over the ranks.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "magrec/pipeline/batch.hpp"

namespace magrec::cli {

// What the plugin reports back.
struct MpiBatchRun {
  int rank = 0, size = 1;
  std::vector<BatchSessionResult> results;  // filled on rank 0 only, in manifest order
  std::string error;                        // non-empty when the plugin could not run
};

// The plugin's one entry point (extern "C", looked up by name).
using MpiRunBatchFunction = void (*)(const BatchManifest* manifest, const BatchOptions* options,
                                     const std::function<void(const BatchSessionResult&)>* on_done, MpiBatchRun* run);
inline constexpr const char* kMpiRunBatchSymbol = "magrec_mpi_run_batch";

// The number of ranks mpirun (Open MPI, MPICH/Hydra, PMIx) announced in the environment; 1 when
// the program was not started by mpirun.
int mpi_world_size_from_environment();
// This process's rank as mpirun announced it (0 when not started by mpirun).
int mpi_rank_from_environment();

// Loads the plugin and runs the batch through it. Throws ExternalToolError when the program was
// started by mpirun but no plugin can be loaded.
MpiBatchRun run_batch_over_mpi(const BatchManifest& manifest, const BatchOptions& options,
                               const std::function<void(const BatchSessionResult&)>& on_done);

}  // namespace magrec::cli
