// libmagrec_mpi.so: `magrec batch` over MPI ranks (loaded by apps/magrec/mpi_plugin.cpp).
//
// Rank 0 hands out sessions one at a time, longest first, to whichever rank asks (dynamic load
// balance), collects the results and returns them in manifest order; ranks 1..R-1 fit the
// sessions they are given (pipeline/batch.hpp run_batch_session, one search thread each) into the
// shared output directory. The numbers do not depend on R: each session is fitted alone with its
// own options. Rank 0 waits with MPI_Iprobe and short sleeps rather than a blocking receive, so
// that it does not spin a core that a worker needs. With --chain the sessions depend on each
// other: rank 0 runs them all, in order, and the other ranks only wait.
//
// After the batch, MPI stays up: rank 0 returns to magrec (sessions.csv, the joint fit with the
// predictor of mpi_joint.cpp) and ends the run with magrec_mpi_finish; ranks 1..R-1 serve the
// joint fit until then (mpi_common.hpp serve_until_done) and finalise before returning.
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include <nlohmann/json.hpp>

#include "../magrec/mpi_plugin.hpp"
#include "mpi_common.hpp"

namespace magrec_mpi_batch {

using magrec::BatchSessionResult;
using magrec::mpi::kTagReady;
using magrec::mpi::kTagWork;

void mpi_root(const magrec::BatchManifest& manifest, const magrec::BatchOptions& options,
              const std::function<void(const BatchSessionResult&)>& on_done, int size, magrec::cli::MpiBatchRun& run) {
  const std::vector<std::size_t> order = magrec::batch_order_longest_first(manifest);
  run.results.resize(manifest.sessions.size());
  for (std::size_t k = 0; k < run.results.size(); ++k) {
    run.results[k].id = manifest.sessions[k].id;
    run.results[k].error = "not run: the batch was interrupted";
  }
  std::size_t next = 0;
  int active = size - 1;
  while (active > 0) {
    MPI_Status status;
    int flag = 0;
    while (MPI_Iprobe(MPI_ANY_SOURCE, kTagReady, MPI_COMM_WORLD, &flag, &status) == MPI_SUCCESS && flag == 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    int bytes = 0;
    MPI_Get_count(&status, MPI_CHAR, &bytes);
    std::string payload(static_cast<std::size_t>(bytes), '\0');
    MPI_Recv(payload.data(), bytes, MPI_CHAR, status.MPI_SOURCE, kTagReady, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (!payload.empty()) {
      const nlohmann::json message = nlohmann::json::parse(payload);
      const auto index = message.at("index").get<std::size_t>();
      run.results.at(index) = magrec::batch_result_from_json(message.at("result"));
      if (on_done) on_done(run.results[index]);
    }
    const bool stop = options.stop_requested && options.stop_requested();
    int work = -1;
    if (next < order.size() && !stop) work = static_cast<int>(order[next++]);
    MPI_Send(&work, 1, MPI_INT, status.MPI_SOURCE, kTagWork, MPI_COMM_WORLD);
    if (work < 0) --active;
  }
}

void mpi_worker(const magrec::BatchManifest& manifest, const magrec::BatchOptions& options) {
  std::string payload;  // empty: the first request
  for (;;) {
    MPI_Send(payload.data(), static_cast<int>(payload.size()), MPI_CHAR, 0, kTagReady, MPI_COMM_WORLD);
    int work = -1;
    MPI_Recv(&work, 1, MPI_INT, 0, kTagWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (work < 0) return;
    const BatchSessionResult r = magrec::run_batch_session(manifest, static_cast<std::size_t>(work), options, 1);
    payload = nlohmann::json{{"index", work}, {"result", magrec::batch_result_to_json(r)}}.dump();
  }
}

}  // namespace magrec_mpi_batch

extern "C" __attribute__((visibility("default"))) void magrec_mpi_run_batch(
    const magrec::BatchManifest* manifest, const magrec::BatchOptions* options,
    const std::function<void(const magrec::BatchSessionResult&)>* on_done, magrec::cli::MpiBatchRun* run) {
  int provided = 0;
  if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
    run->error = "MPI_Init_thread failed";
    return;
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &run->rank);
  MPI_Comm_size(MPI_COMM_WORLD, &run->size);
  try {
    if (run->size == 1 || options->chain) {
      if (run->rank == 0) run->results = magrec::run_batch(*manifest, *options, *on_done);
    } else if (run->rank == 0) {
      magrec_mpi_batch::mpi_root(*manifest, *options, *on_done, run->size, *run);
    } else {
      magrec_mpi_batch::mpi_worker(*manifest, *options);
    }
    if (run->rank == 0) return;  // MPI stays up for the joint fit; magrec_mpi_finish ends it
    magrec::mpi::serve_until_done(*manifest, *options);
  } catch (const std::exception& e) {
    run->error = e.what();
    std::fprintf(stderr, "magrec: MPI rank %d: %s\n", run->rank, e.what());
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
  MPI_Finalize();
}
