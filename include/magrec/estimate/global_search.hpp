// global_search(): an initial guess for fit() from the data alone (no prior), docs/design.md §3.
//
// Stages (the design and its limits are explained in docs/estimation.md; every threshold is a
// field of GlobalSearchPolicy):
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

// Every number that decides how wide the search looks and which candidates live, in one place.
// The defaults suit 0.01-100 deg/s, 0.1-60 s sampling and 10 min-12 h sessions; reconstruct()
// widens the breadth round by round (its escalation schedule). docs/estimation.md §4 explains
// each choice and what measurement set it.
struct GlobalSearchPolicy {
  // Breadth.
  int rate_peaks = 3;                 // peaks of the rate²-weighted excess spectrum used as rate magnitudes
                                      // (and half as many of the plain excess spectrum)
  int directions = 400;               // directions of ω per rate magnitude
  int kinematic_keep = 6;             // kinematic candidates carried on (+ the best of each rate family)
  int dynamic_keep = 4;               // candidates kept at every continuation step (3× after its first step)
  double first_window_turns = 1.0;    // a candidate's first window ≈ this many turns at its rate
  double window_growth = 2.0;         // a continuation window grows by this factor at most per step
  int max_iterations_per_stage = 50;  // of every fit inside the search
  std::vector<std::pair<double, double>> lambda_mu_grid;  // (λ, μ) starts; empty: the built-in 7 points

  // Pruning (one routine for both stages): candidates are ranked by score (Φ over the data's
  // variance on the window), failures and duplicates dropped, and
  double keep_score_ratio = 2.0;  // beyond dynamic_keep, only those within this factor of the best
  int keep_at_most_factor = 4;    // and at most this many times dynamic_keep;
  // a continuation candidate whose Φ on its window exceeds the best finished Φ is dropped (Φ on a
  // prefix bounds Φ on the session from below). Two candidates are one solution when their
  // attitudes differ by less than same_attitude_rad, ω by less than same_rate_fraction of |ω|, λ
  // and μ each by less than same_inertia_ratio.
  double same_attitude_rad = 0.02;
  double same_rate_fraction = 2e-3;
  double same_inertia_ratio = 2e-3;

  // Kinematic stage.
  int kinematic_samples = 240;      // closed-form attitudes from at most this many samples of a window
  double polish_rate_change = 0.2;  // a polish moving |ω| by more (relative) keeps the closed form too

  // Continuation windows: the next window is where the extrapolated fit's running mean (over
  // horizon_run samples) of |residual|²/3 exceeds (horizon_sigmas σ_w)², or once everything is
  // free max of that and (horizon_signal_fraction × RMS signal)², clamped to
  // [min_window_growth w, window_growth w], and the whole span beyond snap_to_span of it.
  double horizon_sigmas = 3.0;
  double horizon_signal_fraction = 0.1;  // ~0.1 rad of phase: well inside the next fit's basin
  int horizon_run = 5;
  double min_window_growth = 1.15;
  double snap_to_span = 0.8;
  int max_steps = 200;
  // Step rejection: a fit (everything free, the same free set as its previous one) on a window
  // more than retreat_min_growth × its previous window whose residual variance exceeds
  // retreat_variance_ratio × its previous one is undone, and the step shortened to the square
  // root of its growth.
  double retreat_variance_ratio = 2.0;
  double retreat_min_growth = 1.3;

  // Variants of the leader: misaligned by ± misalignment_variant_rad about each axis (whenever its
  // window has grown misalignment_scan_growth-fold since the last scan), and after a track loss
  // (residual variance above track_loss_ratio × the best leader's) misaligned and rate-scaled
  // by rate_variants, at most max_reseeds times.
  double misalignment_variant_rad = 0.2;
  double misalignment_scan_growth = 4.0;
  std::vector<double> rate_variants = {0.96, 0.98, 1.02, 1.04};
  double track_loss_ratio = 1.3;
  int max_reseeds = 3;
};

// How a search runs, as a caller of reconstruct() chooses it.
struct GlobalSearchSettings {
  int threads = 2;         // worker threads (>= 1)
  std::uint64_t seed = 1;  // seeds the direction set's random rotation and tie-breaks
  // Called from the calling thread with a stage description and the fraction done (0..1).
  std::function<void(const std::string& stage, double fraction)> progress;
  GlobalSearchPolicy policy;
};

// What global_search() needs besides: the parameters held, and the calibration and regressors of
// its last-level fits (reconstruct() derives them from its own options and the data). The fits
// of the search otherwise use FitOptions' defaults (their iteration budget is the policy's; no
// robust loss, no covariance, no constant torque).
struct GlobalSearchOptions : GlobalSearchSettings {
  FixedParameters fixed;  // held in every fit of the search (an "epsilon" entry is ignored)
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
