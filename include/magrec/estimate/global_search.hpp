// global_search(): an initial guess for fit() from the data alone (no prior), docs/design.md §3.
//
// Stages (the design and its limits are explained in docs/estimation.md):
//  1. Rate scale: peaks of the (rate²-weighted) excess of the measured components' spectrum over
//     the TEME field's, and direct "chord" estimates of ω from the first samples.
//  2. Kinematic stage: for every candidate ω (each magnitude × a deterministic set of directions,
//     the chord estimates, no rotation) on its own first window (~1 turn), the attitude and bias
//     follow in closed form (kinematic_start.hpp; rigid rotation at constant body rate, A = I);
//     the best by unexplained variance are polished by the local fit with the kinematic model.
//     The best of every rate estimate ("family") is carried on, and so is the closed-form
//     candidate when the polish moved |ω| by more than 20 %.
//  3. Continuation: each kinematic candidate × a small grid of physically plausible (λ, μ) is
//     fitted with the full dynamic model over windows that grow to where the fitted motion stops
//     explaining the data (at most ×window_growth per step), freeing λ, μ with the device angles,
//     then p; near-equivalent candidates are kept while the data cannot tell them apart,
//     misaligned variants of the best are re-tried, a leader whose residual variance jumps is
//     re-seeded (misaligned and rate-scaled variants), every result is relabelled to the
//     acute-angle axis convention, finished candidates are not refitted, hopeless ones (Φ on a
//     prefix above the best finished Φ) are dropped, and the lowest Φ on the whole session wins.
// Deterministic: every choice follows from `seed`; work is assigned to `threads` workers by
// candidate index and reduced in index order, so the result is bit-identical whatever the
// number of threads. Units: times s since t1, h nT (device frame D), ω rad/s.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "magrec/environment/environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/forward_model.hpp"

namespace magrec {

struct GlobalSearchOptions {
  FitOptions fit;          // fixed parameters and tolerances of the fits (max_iterations per stage is own)
  int threads = 2;         // worker threads (>= 1)
  std::uint64_t seed = 1;  // seeds the direction set's random rotation and tie-breaks
  // Called from the calling thread with a stage description and the fraction done (0..1).
  std::function<void(const std::string& stage, double fraction)> progress;

  // Tuning (defaults suit 0.01-100 deg/s, 0.1-60 s sampling, 10 min-12 h sessions).
  std::vector<std::pair<double, double>> lambda_mu_grid;  // empty: the built-in 7-point grid
  int rate_peaks = 3;                                     // spectral peaks used as rate magnitudes
  int directions = 400;                                   // directions of ω per magnitude
  int kinematic_keep = 6;  // kinematic candidates carried into the dynamic stage (+ the best of each family)
  int dynamic_keep = 4;                                   // candidates kept at every continuation step
  double window_growth = 2.0;                             // continuation: a window grows by this factor at most
  double first_window_turns = 1.0;                        // T0 ≈ this many turns at the dominant rate (clamped)
  int max_iterations_per_stage = 50;
  // The magnetometer calibration of the continuation's fits once everything is free (earlier
  // stages always use S = I): reconstruct() sets it when the data have shown they need one.
  Calibration stage_calibration = Calibration::kNone;
  // Bias regressors of those fits (one value per time of the search's samples; linear_terms.hpp).
  std::vector<BiasRegressor> stage_regressors;
};

struct GlobalSearchCandidate {
  InitialGuess guess;
  double phi_nT2 = 0.0;  // on the full session
  double sigma_nT = 0.0;
  bool converged = false;
};

struct GlobalSearchResult {
  InitialGuess guess;                            // the best candidate: start fit() from it
  double phi_nT2 = 0.0;                          // its Φ on the full session
  std::vector<GlobalSearchCandidate> finalists;  // sorted by Φ, best first
  std::vector<double> rate_candidates_rad_s;     // stage 1's magnitudes
  std::vector<std::string> log;                  // one line per stage, for verbose output
};

// `times_s` (s since environment.t1(), increasing) and `h_measured_nT` (3 x N, D) are the whole
// session; `factory` builds the dynamic model on any prefix of `times_s`. Throws InputError for
// too few data, NumericalError if no candidate could be evaluated.
GlobalSearchResult global_search(const Environment& environment, const std::vector<double>& times_s,
                                 const Eigen::Matrix3Xd& h_measured_nT, const ForwardModelFactory& factory,
                                 const GlobalSearchOptions& options = {});

}  // namespace magrec
