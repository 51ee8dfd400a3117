// What the two halves of libmagrec_mpi.so share (mpi_batch.cpp: the sessions of a batch;
// mpi_joint.cpp: the joint fit's integrations and the end of the run): the message tags on
// MPI_COMM_WORLD, the polite wait, and the worker ranks' loop after the batch.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "magrec/pipeline/batch.hpp"

namespace magrec::mpi {

// The batch (mpi_batch.cpp).
inline constexpr int kTagReady = 1;  // worker -> root: give me a session (payload: "" or a result)
inline constexpr int kTagWork = 2;   // root -> worker: the session index, or -1 for "no more"
// After the batch (mpi_joint.cpp), root -> worker unless said.
inline constexpr int kTagJointStart = 10;       // chars, JSON: shared, the batch's results, ids, time hashes
inline constexpr int kTagJointPoints = 11;      // doubles: count, then per session its index and its point
inline constexpr int kTagJointPrediction = 12;  // worker -> root, doubles: index, ok, columns, h, Jacobian
inline constexpr int kTagJointStop = 13;        // the joint fit is over (no payload)
inline constexpr int kTagDone = 14;             // the run is over: finalise (no payload)

// Waits until done() is true, sleeping between tries: 20 µs at first, doubling up to 1 ms. A
// blocking MPI wait (MPI_Recv, MPI_Wait, MPI_Barrier) spins a core in Open MPI, which on a
// machine with few cores another rank needs; the short first sleeps keep the joint fit's
// exchanges (one per evaluation, milliseconds each) quick.
template <class Done>
void wait_politely(Done&& done) {
  auto pause = std::chrono::microseconds(20);
  while (!done()) {
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::microseconds(1000));
  }
}

// Ranks 1..R-1 after the batch: serve rank 0's joint fit (if it runs one) until it says the run is
// over (kTagDone). Throws on what it cannot serve; the caller aborts the run.
void serve_until_done(const BatchManifest& manifest, const BatchOptions& options);

}  // namespace magrec::mpi
