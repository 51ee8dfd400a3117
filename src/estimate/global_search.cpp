// The global search: rate spectrum -> kinematic grid over body rates with closed-form attitudes
// -> dynamic continuation over growing windows from a (λ, μ) grid. Units: s since t1, nT (D),
// rad/s. See global_search.hpp and docs/estimation.md.
#include "magrec/estimate/global_search.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <tuple>

#include "magrec/core/error.hpp"
#include "magrec/core/robust_stats.hpp"
#include "magrec/estimate/body_frame_convention.hpp"
#include "magrec/estimate/kinematic_model.hpp"
#include "magrec/estimate/kinematic_start.hpp"
#include "magrec/estimate/rate_spectrum.hpp"
#include "parallel.hpp"

namespace magrec {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Continuation horizon: once everything is free, the extrapolated motion may depart from the data
// by this fraction of the RMS signal (about a 0.1 rad turn of the field) before the next window
// stops. Before that, only by 3 σ of the fit (see the continuation below).
constexpr double kHorizonSignalFraction = 0.1;
// Kinematic polish: a relative change of |ω| beyond this keeps the closed-form candidate too,
// as a family of its own (family ids offset by kUnpolishedFamily).
constexpr double kPolishRateChange = 0.2;
constexpr int kUnpolishedFamily = 1000;
// Rate factors of the re-seeded variants of a leader (track-loss re-seeding, below).
constexpr double kRateScan[] = {0.96, 0.98, 1.02, 1.04};
// Track loss: the leader's residual variance grew by more than this from one step to the next.
constexpr double kTrackLossRatio = 1.3;
constexpr int kMaxReseeds = 3;

struct Candidate {
  InitialGuess guess;
  double phi = kInf;      // Φ on the candidate's current window
  double score = kInf;    // Φ / (the data's variance about their mean on that window): comparable across windows
  double window_s = 0.0;  // its current window [t1, t1 + window_s]
  bool converged = false;
  bool finished = false;  // fitted on the whole session with everything free: never refitted
  int family = 0;         // kinematic stage: which rate estimate it came from
};

// A uniform double in [0, 1) from 53 random bits (the same on every platform).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// A random rotation (Shoemake's uniform quaternion) from the seed.
Eigen::Matrix3d seeded_rotation(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const double u1 = uniform01(rng), u2 = uniform01(rng), u3 = uniform01(rng);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const double t2 = 2.0 * std::numbers::pi * u2, t3 = 2.0 * std::numbers::pi * u3;
  const Quaternion4 q(b * std::cos(t3), a * std::sin(t2), a * std::cos(t2), b * std::sin(t3));
  return quaternion_to_matrix(q);
}

// `count` nearly uniform unit vectors (Fibonacci lattice), turned by a seeded rotation.
std::vector<Eigen::Vector3d> sphere_directions(int count, std::uint64_t seed) {
  const Eigen::Matrix3d turn = seeded_rotation(seed);
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < count; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / count;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * k;
    out.push_back(turn * Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z));
  }
  return out;
}

double attitude_angle(const Quaternion4& a, const Quaternion4& b) {
  return 2.0 * std::acos(std::min(1.0, std::abs(a.dot(b))));
}

bool same_solution(const Candidate& a, const Candidate& b) {
  const double omega_scale = std::max(a.guess.state.omega_body_rad_s.norm(), 1e-5);
  return attitude_angle(a.guess.state.q_body_to_teme, b.guess.state.q_body_to_teme) < 0.02 &&
         (a.guess.state.omega_body_rad_s - b.guess.state.omega_body_rad_s).norm() < 2e-3 * omega_scale &&
         std::abs(a.guess.parameters.lambda - b.guess.parameters.lambda) < 2e-3 &&
         std::abs(a.guess.parameters.mu - b.guess.parameters.mu) < 2e-3;
}

// Sorts by score (index breaks ties), removes duplicates and failures, keeps `keep`. With
// `every_family`, the best of each family missing from those joins them: scores on windows of
// different lengths are only roughly comparable, and a strongly nutating fast rotator is poorly
// explained by a constant rate, so no rate estimate is dropped before the dynamic stage.
void select(std::vector<Candidate>& c, std::size_t keep, bool every_family = false) {
  std::vector<std::size_t> order(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return c[x].score < c[y].score; });
  std::vector<Candidate> kept;
  auto try_keep = [&](std::size_t i) {
    if (!std::isfinite(c[i].score)) return;
    bool duplicate = false;
    for (const auto& k : kept) duplicate = duplicate || same_solution(k, c[i]);
    if (!duplicate) kept.push_back(c[i]);
  };
  for (std::size_t i : order) {
    if (kept.size() >= keep) break;
    try_keep(i);
  }
  if (every_family) {
    for (std::size_t i : order) {
      bool present = false;
      for (const auto& k : kept) present = present || k.family == c[i].family;
      if (!present) try_keep(i);
    }
  }
  c = std::move(kept);
}

std::vector<std::pair<double, double>> default_lambda_mu_grid() {
  // One point per ordering of the principal moments (I1 = λ, I2 = 1 + λμ, I3 = 1), moment ratios
  // ~1.25-1.5, plus the sphere.
  return {{1.5, 0.25 / 1.5}, {1.5, -0.2 / 1.5}, {1.25, 0.4}, {0.8, 0.3125},
          {0.8, -0.4125},    {2.0 / 3.0, -0.3}, {1.0, 0.0}};
}

// The free set of continuation level 0 (attitude and ω), 1 (+ λ, μ and the device angles) and
// 2 (+ p: everything). The device angles come with the inertia ratios: for a fast, strongly
// nutating rotator a misalignment of a few degrees between the principal and the device axes
// changes the measured field by 10³ nT within one turn, and a fit that must hold A = I drifts into
// a compensating wrong (λ, μ) from which the continuation never recovers.
constexpr int kMaxLevel = 2;
// The degrees of freedom of the search's fits: all but ε (the search has no constant torque).
constexpr double kSearchParameters = kNumFitParameters - 1;
std::array<bool, kNumFitParameters> free_set_of_step(int step) {
  std::array<bool, kNumFitParameters> f{};
  for (int j = kTheta1; j <= kOmega3; ++j) f[static_cast<std::size_t>(j)] = true;
  if (step >= 1) f[kLambda] = f[kMu] = f[kGamma] = f[kAlpha] = f[kBeta] = true;
  if (step >= 2) f[kP1] = f[kP2] = f[kP3] = true;
  return f;
}

FixedParameters fixed_for(const std::array<bool, kNumFitParameters>& stage_free,
                          const std::array<bool, kNumFitParameters>& user_fixed) {
  FixedParameters f;
  const auto& names = fit_parameter_names();
  for (int j = kOmega1; j < kNumFitParameters; ++j) {
    const auto k = static_cast<std::size_t>(j);
    if (!stage_free[k] || user_fixed[k]) f.by_name[names[k]] = std::nullopt;
  }
  if (!stage_free[kTheta1]) f.by_name["attitude"] = std::nullopt;
  return f;
}

// The session's data and derived quantities shared by the stages.
struct SearchSession {
  const std::vector<double>& t;
  const Eigen::Matrix3Xd& h;
  Eigen::Matrix3Xd field;  // TEME field at every time
  double span = 0.0, dt = 0.0;

  std::size_t count_within(double window_s) const {
    std::size_t c = 0;
    while (c < t.size() && t[c] <= window_s + 1e-9) ++c;
    return c;
  }
  // Σ |h − mean|² over the first `count` samples (> 0).
  double variance_sum(std::size_t count) const {
    const Eigen::Matrix3Xd head = h.leftCols(static_cast<Eigen::Index>(count));
    const Eigen::Vector3d mean = head.rowwise().mean();
    return std::max((head.colwise() - mean).squaredNorm(), 1e-300);
  }
};

// The first window for a rate magnitude: about `turns` turns, at least 20 samples, at most the span.
double first_window(const SearchSession& s, double rate, double turns, double slow_window) {
  const double w = rate > 0.0 ? turns * 2.0 * std::numbers::pi / rate : slow_window;
  return std::clamp(w, std::min(20.0 * s.dt, s.span), s.span);
}

}  // namespace

GlobalSearchResult global_search(const Environment& environment, const std::vector<double>& times_s,
                                 const Eigen::Matrix3Xd& h_measured_nT, const ForwardModelFactory& factory,
                                 const GlobalSearchOptions& options) {
  const std::size_t n = times_s.size();
  if (n < 10 || h_measured_nT.cols() != static_cast<Eigen::Index>(n)) {
    throw InputError(fmt::format("global search: {} measurements are too few (need at least 10)", n));
  }
  if (!h_measured_nT.allFinite()) throw InputError("global search: the measurements contain a non-finite value");
  const int threads = std::max(1, options.threads);
  double reported = 0.0;  // the fraction never goes back, even when the leading candidate changes
  auto report = [&](const std::string& stage, double fraction) {
    reported = std::max(reported, std::clamp(fraction, 0.0, 1.0));
    if (options.progress) options.progress(stage, reported);
  };
  GlobalSearchResult result;
  // The search runs without a constant torque (ε held at 0 and no torque axis): only the final
  // fit (reconstruct()) frees it, from the search's answer.
  FitOptions search_fit = options.fit;
  search_fit.torque_axis = 0;
  search_fit.fixed.by_name.erase("epsilon");
  const std::array<bool, kNumFitParameters> user_fixed = fit_fixed_mask(search_fit.fixed, 0);
  ModelParameters base_params;  // user-fixed values, defaults (A = I, p = 0) elsewhere
  RotationalState base_state;
  search_fit.fixed.apply(base_state, base_params);
  // One of λ, μ fixed: the other starts inside the physical range the fixed one leaves (λ = 3.5
  // with the default μ = 0 is not a body).
  const std::vector<std::pair<double, double>> lm_grid_given_fixed = lambda_mu_grid_given_fixed(
      user_fixed[kLambda] ? std::optional<double>(base_params.lambda) : std::nullopt,
      user_fixed[kMu] ? std::optional<double>(base_params.mu) : std::nullopt,
      options.lambda_mu_grid.empty() ? default_lambda_mu_grid() : options.lambda_mu_grid);
  if (!inertia_ratios_physical(base_params.lambda, base_params.mu))
    std::tie(base_params.lambda, base_params.mu) = lm_grid_given_fixed[lm_grid_given_fixed.size() / 2];

  SearchSession session{times_s, h_measured_nT, Eigen::Matrix3Xd(3, static_cast<Eigen::Index>(n))};
  session.span = times_s.back() - times_s.front();
  {
    std::vector<double> steps(n - 1);
    for (std::size_t k = 0; k + 1 < n; ++k) steps[k] = times_s[k + 1] - times_s[k];
    session.dt = median_of(std::move(steps));
    Eigen::Vector3d r_km, h_teme;
    for (std::size_t k = 0; k < n; ++k) {
      environment.evaluate(times_s[k], r_km, h_teme);
      session.field.col(static_cast<Eigen::Index>(k)) = h_teme;
    }
  }

  // 1. Rate scale. The field's own variation along the orbit has the same spectral power in any
  // constant attitude (power summed over components is rotation invariant), so the power the
  // rotation adds is the excess of the measured spectrum over the TEME field's.
  report("rate spectrum", 0.0);
  const double max_rate = std::min(std::numbers::pi / session.dt, 150.0 * std::numbers::pi / 180.0);
  const double min_rate = 2.0 * std::numbers::pi / session.span;
  RateSpectrum spectrum = rate_spectrum(times_s, h_measured_nT, min_rate, max_rate);
  const RateSpectrum field_spectrum = rate_spectrum(times_s, session.field, min_rate, max_rate);
  for (std::size_t k = 0; k < spectrum.amplitude_nT2.size(); ++k) {
    spectrum.amplitude_nT2[k] -= field_spectrum.amplitude_nT2[k];
  }
  // Slow modulations of the body-frame field (nutation, the orbit) put broad power at low rates;
  // weighting by rate² (the spectrum of the field's time derivative) brings out the rotation
  // lines. Peaks of both the weighted and the plain excess spectrum are tried.
  RateSpectrum weighted = spectrum;
  for (std::size_t k = 0; k < weighted.amplitude_nT2.size(); ++k) {
    weighted.amplitude_nT2[k] *= weighted.rate_rad_s[k] * weighted.rate_rad_s[k];
  }
  std::vector<RatePeak> peaks = rate_spectrum_peaks(weighted, options.rate_peaks);
  for (const RatePeak& p : rate_spectrum_peaks(spectrum, std::max(1, options.rate_peaks / 2))) {
    bool known = false;
    for (const RatePeak& q : peaks) known = known || std::abs(std::log(p.rate_rad_s / q.rate_rad_s)) < 0.05;
    if (!known) peaks.push_back(p);
  }

  // 2. Kinematic stage: rate candidates, each on its own first window.
  const double slow_window = std::min(session.span, std::max(40.0 * session.dt, 1200.0));
  struct RateGroup {
    double window_s;
    std::vector<Eigen::Vector3d> omegas;
    int family;  // 0: no or slow rotation; then one per spectral peak; then the chord estimates
  };
  std::vector<RateGroup> groups;
  const std::vector<Eigen::Vector3d> directions = sphere_directions(options.directions, options.seed);
  auto add_group = [&](double magnitude, double window, int family) {
    RateGroup g{window, {}, family};
    if (magnitude == 0.0)
      g.omegas.push_back(Eigen::Vector3d::Zero());
    else
      for (const auto& d : directions) g.omegas.push_back(magnitude * d);
    groups.push_back(std::move(g));
  };
  add_group(0.0, slow_window, 0);
  for (double turn_angle : {0.5, 1.5}) add_group(turn_angle / slow_window, slow_window, 0);
  int family = 0;
  for (const RatePeak& p : peaks) {
    if (!(p.amplitude_nT2 > 0.0)) continue;
    result.rate_candidates_rad_s.push_back(p.rate_rad_s);
    const double window = first_window(session, p.rate_rad_s, options.first_window_turns, slow_window);
    ++family;
    for (double f : {0.9, 1.0, 1.1}) add_group(f * p.rate_rad_s, window, family);
  }
  // Direct estimates from the chords of the first samples (fast rotation, coarse sampling: where
  // a grid of directions would have to be very fine).
  for (std::size_t count : {8, 16, 32}) {
    if (count > n) break;
    const Eigen::Vector3d omega = chord_rate_estimate(times_s, h_measured_nT, count);
    const double rate = omega.norm();
    if (!(rate > 0.0)) continue;
    RateGroup g{first_window(session, rate, options.first_window_turns, slow_window), {}, family + 1};
    const Eigen::Vector3d u = omega.unitOrthogonal(), v = omega.normalized().cross(u);
    for (double f : {0.97, 1.0, 1.03}) {
      g.omegas.push_back(f * omega);
      for (int k = 0; k < 6; ++k) {  // a ring 3° around the estimate
        const double a = k * std::numbers::pi / 3.0, tilt = 3.0 * std::numbers::pi / 180.0;
        g.omegas.push_back(
            f * rate * (std::cos(tilt) * omega.normalized() + std::sin(tilt) * (std::cos(a) * u + std::sin(a) * v)));
      }
    }
    groups.push_back(std::move(g));
  }
  result.log.push_back(fmt::format("rate spectrum: {} peaks ({} deg/s)", result.rate_candidates_rad_s.size(), [&] {
    std::string text;
    for (double r : result.rate_candidates_rad_s)
      text += fmt::format("{}{:.4g}", text.empty() ? "" : ", ", r * 180.0 / std::numbers::pi);
    return text;
  }()));

  report("kinematic grid", 0.02);
  std::vector<Candidate> grid;
  for (const RateGroup& g : groups) {
    // The window's samples, decimated to at most 240 for the closed-form solutions.
    const std::size_t count = session.count_within(g.window_s);
    const std::size_t stride = std::max<std::size_t>(1, count / 240);
    std::vector<double> sub_t;
    std::vector<Eigen::Index> pick;
    for (std::size_t k = 0; k < count; k += stride) {
      pick.push_back(static_cast<Eigen::Index>(k));
      sub_t.push_back(times_s[k]);
    }
    Eigen::Matrix3Xd sub_h(3, static_cast<Eigen::Index>(pick.size())),
        sub_field(3, static_cast<Eigen::Index>(pick.size()));
    for (std::size_t i = 0; i < pick.size(); ++i) {
      sub_h.col(static_cast<Eigen::Index>(i)) = h_measured_nT.col(pick[i]);
      sub_field.col(static_cast<Eigen::Index>(i)) = session.field.col(pick[i]);
    }
    const Eigen::Vector3d mean = sub_h.rowwise().mean();
    const double variance = std::max((sub_h.colwise() - mean).squaredNorm(), 1e-300);
    std::vector<Candidate> part(g.omegas.size());
    detail::parallel_for(static_cast<int>(g.omegas.size()), threads, [&](int i) {
      const auto k = static_cast<std::size_t>(i);
      const KinematicStart s = kinematic_start(sub_t, sub_h, sub_field, g.omegas[k]);
      part[k].guess.state.omega_body_rad_s = g.omegas[k];
      part[k].guess.state.q_body_to_teme = s.q_body_to_teme;
      part[k].guess.parameters = base_params;
      part[k].phi = s.phi_nT2;
      part[k].score = s.phi_nT2 / variance;
      part[k].window_s = g.window_s;
      part[k].family = g.family;
    });
    select(part, static_cast<std::size_t>(options.kinematic_keep));
    grid.insert(grid.end(), part.begin(), part.end());
  }
  const std::size_t grid_size = grid.size();
  select(grid, static_cast<std::size_t>(3 * options.kinematic_keep), true);

  // Polish the best with the kinematic model on every sample of their windows. A polish that
  // moves |ω| far from its rate estimate (a strongly nutating fast rotator is poorly explained by
  // a constant rate over a turn, and the local fit slides to a slow compromise) does not replace
  // the closed-form candidate: both go on, the unpolished one as a family of its own.
  const std::vector<Candidate> unpolished = grid;
  FitOptions kin_options = search_fit;
  kin_options.fixed = FixedParameters::parse("p,inertia,device");
  kin_options.max_iterations = options.max_iterations_per_stage;
  kin_options.compute_covariance = false;
  kin_options.robust_loss = RobustLoss::kNone;
  report("kinematic refinement", 0.08);
  detail::parallel_for(static_cast<int>(grid.size()), threads, [&](int i) {
    Candidate& c = grid[static_cast<std::size_t>(i)];
    const std::size_t count = session.count_within(c.window_s);
    const KinematicModel kinematic(
        environment, std::vector<double>(times_s.begin(), times_s.begin() + static_cast<std::ptrdiff_t>(count)));
    try {
      const FitResult r =
          fit(kinematic, h_measured_nT.leftCols(static_cast<Eigen::Index>(count)), c.guess, kin_options);
      c.guess.state = r.initial_state;
      c.phi = r.phi_nT2;
      c.score = r.phi_nT2 / session.variance_sum(count);
    } catch (const NumericalError&) {
      c.score = kInf;
    }
  });
  for (std::size_t i = 0; i < unpolished.size(); ++i) {
    const double before = unpolished[i].guess.state.omega_body_rad_s.norm();
    const double after = grid[i].guess.state.omega_body_rad_s.norm();
    if (before > 0.0 && !(std::abs(after / before - 1.0) <= kPolishRateChange)) {
      Candidate keep = unpolished[i];
      keep.family += kUnpolishedFamily;
      grid.push_back(keep);
    }
  }
  select(grid, static_cast<std::size_t>(options.kinematic_keep), true);
  if (grid.empty()) throw NumericalError("global search: no kinematic candidate could be evaluated");
  result.log.push_back(
      fmt::format("kinematic stage: {} rate candidates, best {:.3g} deg/s, unexplained variance {:.3g} "
                  "on {:.0f} s",
                  grid_size, grid.front().guess.state.omega_body_rad_s.norm() * 180.0 / std::numbers::pi,
                  grid.front().score, grid.front().window_s));

  // 3. Continuation of the dynamic fit from every kinematic candidate × (λ, μ) grid point.
  const std::vector<std::pair<double, double>>& lm_grid = lm_grid_given_fixed;
  std::vector<Candidate> candidates;
  for (const Candidate& k : grid) {
    for (const auto& [lambda, mu] : lm_grid) {
      Candidate c = k;
      c.guess.parameters = base_params;
      if (!user_fixed[kLambda]) c.guess.parameters.lambda = lambda;
      if (!user_fixed[kMu]) c.guess.parameters.mu = mu;
      clamp_inertia_ratios(c.guess.parameters.lambda, c.guess.parameters.mu);
      candidates.push_back(c);
    }
  }
  // Continuation. At step s every candidate is fitted on its window [t1, t1 + w] with the free
  // set of level min(s, 2) (attitude and ω; + λ, μ, device angles; + p). Its next window is
  // where the fitted motion, extrapolated, stops explaining the data: the first later sample
  // where the running mean of |residual|²/3 over 5 samples exceeds (3 σ_w)², or, from the level
  // everything is free on, max((3 σ_w)², (0.1 s_w)²), σ_w the fit's RMS and s_w the RMS of the
  // data about their mean, clamped to [1.15 w, g w]
  // (g = window_growth), and the whole span once within 20 % of it. A candidate fitted on the
  // whole span with everything free is finished (never refitted); a candidate whose Φ on its
  // window already exceeds the best finished Φ is dropped. The search ends when every candidate
  // is finished.
  const double growth = std::max(1.15, options.window_growth);
  auto snap = [&](double w) { return w >= 0.8 * session.span ? session.span : std::min(w, session.span); };
  const double first_min = [&] {
    double w = session.span;
    for (const Candidate& c : candidates) w = std::min(w, c.window_s);
    return w;
  }();
  // The 24 equivalent labellings of the principal axes are reduced to the acute-angle one
  // (body_frame_convention.hpp) unless the user fixed a parameter the relabelling would change.
  bool may_relabel = true;
  for (int j = kP1; j < kNumFitParameters; ++j)
    may_relabel = may_relabel && (j == kEpsilon || !user_fixed[static_cast<std::size_t>(j)]);
  std::vector<double> next_window(candidates.size());
  for (std::size_t i = 0; i < candidates.size(); ++i) next_window[i] = candidates[i].window_s;
  // Misalignment scan. Rotating the principal axes against the device by a small rotation a
  // (A' = A Exp(a), Q' = Q ∘ exp(a), ω' = Exp(a)ᵀ ω, p' = Exp(a)ᵀ p, same moments) leaves the
  // device-frame kinematics unchanged; only the dynamics tells the hypotheses apart, and only over
  // long windows. A fast rotator whose axes were fitted on short windows can get locked into a
  // compensating wrong solution, so whenever the best candidate's window has grown 4-fold since
  // the last scan (from the step everything is free on), 6 variants of it with a = ±0.2 rad
  // about each axis join the candidates.
  const bool scan_misalignment = !user_fixed[kGamma] && !user_fixed[kAlpha] && !user_fixed[kBeta];
  const bool scan_rate = !user_fixed[kOmega1] && !user_fixed[kOmega2] && !user_fixed[kOmega3];
  // `base` is a copy: push_back may reallocate `candidates`.
  auto add_variants = [&](const Candidate base, double window, bool misalignment, bool rate) {
    if (misalignment) {
      for (int axis = 0; axis < 3; ++axis) {
        for (double sign : {-1.0, 1.0}) {
          Eigen::Vector3d a = Eigen::Vector3d::Zero();
          a[axis] = sign * 0.2;
          const Eigen::Matrix3d turn = rotation_matrix_from_vector(a);
          Candidate v = base;
          v.finished = false;
          const Eigen::Matrix3d device =
              device_matrix(base.guess.parameters.gamma_rad, base.guess.parameters.alpha_rad,
                            base.guess.parameters.beta_rad) *
              turn;
          const Eigen::Vector3d angles = device_angles_from_matrix(device);
          v.guess.parameters.gamma_rad = angles[0];
          v.guess.parameters.alpha_rad = angles[1];
          v.guess.parameters.beta_rad = angles[2];
          v.guess.parameters.p_seed = turn.transpose() * base.guess.parameters.p_seed;
          v.guess.state.omega_body_rad_s = turn.transpose() * base.guess.state.omega_body_rad_s;
          v.guess.state.q_body_to_teme =
              quaternion_multiply(base.guess.state.q_body_to_teme, quaternion_from_rotation_vector(a));
          candidates.push_back(v);
          next_window.push_back(window);
        }
      }
    }
    if (rate) {
      for (double f : kRateScan) {
        Candidate v = base;
        v.finished = false;
        v.guess.state.omega_body_rad_s *= f;
        candidates.push_back(v);
        next_window.push_back(window);
      }
    }
  };
  // Track-loss re-seeding. With everything free, the best fit's residual variance should stay
  // at the noise level as the window grows; when it grows by more than kTrackLossRatio from one
  // step to the next, the leader has left its basin (on windows shorter than the nutation
  // period neighbouring minima fit equally well, differing in |ω| by a few per cent or in the
  // misalignment). Variants of the previous leader — misaligned by ±0.2 rad, |ω| scaled by
  // kRateScan — are then fitted on the window where the loss showed (at most kMaxReseeds times).
  auto residual_variance = [&](const Candidate& c) {  // σ² per component, degrees of freedom removed
    const double dof = 3.0 * static_cast<double>(session.count_within(c.window_s)) - kSearchParameters - 3.0;
    return c.phi / std::max(1.0, dof);
  };
  int reseeds = 0;
  std::optional<Candidate> best_leader;  // the leader with the lowest residual variance so far
  std::vector<std::pair<Candidate, double>> reseed;  // bases, window
  double last_scan_window = 0.0;
  for (int s = 0; s < 200; ++s) {
    const int level = std::min(s, kMaxLevel);
    if (!reseed.empty()) {
      for (const auto& [base, window] : reseed) add_variants(base, window, scan_misalignment, scan_rate);
      reseed.clear();
    } else if (scan_misalignment && level >= kMaxLevel && candidates.front().window_s < session.span &&
               candidates.front().window_s >= 4.0 * last_scan_window) {
      last_scan_window = candidates.front().window_s;
      add_variants(candidates.front(), std::max(candidates.front().window_s, next_window.front()), true, false);
    }
    const Candidate leader_before = candidates.front();
    const double best_window = candidates.front().window_s;
    report(fmt::format("dynamic fit, step {} ({} candidates, window {:.0f} s)", s + 1, candidates.size(), best_window),
           0.1 + 0.9 * std::log(best_window / first_min) / std::max(1e-9, std::log(session.span / first_min)));
    FitOptions stage_options = search_fit;
    stage_options.fixed = fixed_for(free_set_of_step(level), user_fixed);
    stage_options.max_iterations = options.max_iterations_per_stage;
    stage_options.compute_covariance = false;
    stage_options.robust_loss = RobustLoss::kNone;
    // The continuation was tuned with the solver in (λ, μ); the (k1, k3) coordinates straighten
    // the final fit's valley but change which basin short windows fall into (measured: the
    // recovery case sso_0p013dps_torqued is lost with them), so the stages keep (λ, μ).
    stage_options.inertia_in_k1_k3 = false;
    if (level >= kMaxLevel) stage_options.calibration = options.stage_calibration;
    std::size_t fits = 0;
    for (const Candidate& c : candidates) fits += c.finished ? 0 : 1;
    detail::parallel_for(static_cast<int>(candidates.size()), threads, [&](int i) {
      const auto ci = static_cast<std::size_t>(i);
      Candidate& c = candidates[ci];
      if (c.finished) return;
      c.window_s = next_window[ci];
      const std::size_t count = session.count_within(c.window_s);
      try {
        const std::unique_ptr<ForwardModel> model =
            factory(std::vector<double>(times_s.begin(), times_s.begin() + static_cast<std::ptrdiff_t>(count)));
        FitOptions window_options = stage_options;
        if (level >= kMaxLevel) {
          for (const BiasRegressor& b : options.stage_regressors)
            window_options.bias_regressors.push_back(
                BiasRegressor{b.name, b.unit, std::vector<double>(b.values.begin(), b.values.begin() + static_cast<std::ptrdiff_t>(count))});
        }
        const FitResult r =
            fit(*model, h_measured_nT.leftCols(static_cast<Eigen::Index>(count)), c.guess, window_options);
        c.guess.state = r.initial_state;
        c.guess.parameters = r.parameters;
        if (level >= 1 && may_relabel) canonicalise_body_frame(c.guess.state, c.guess.parameters);
        c.phi = r.phi_nT2;
        c.score = r.phi_nT2 / session.variance_sum(count);
        c.converged = r.converged;
        next_window[ci] = c.window_s;
        if (c.window_s >= session.span) {
          c.finished = level >= kMaxLevel;
          return;
        }
        // Where does the fitted motion stop explaining the data?
        const double trial = snap(growth * c.window_s);
        const std::size_t trial_count = session.count_within(trial);
        const std::unique_ptr<ForwardModel> longer =
            factory(std::vector<double>(times_s.begin(), times_s.begin() + static_cast<std::ptrdiff_t>(trial_count)));
        Eigen::Matrix3Xd h_model;
        longer->predict(c.guess.state, c.guess.parameters, h_model, nullptr);
        h_model = r.calibration.matrix * h_model;  // S = I but in a calibrated continuation
        const auto regressors_at = static_cast<Eigen::Index>(r.calibration.terms.size() - 3 * window_options.bias_regressors.size());
        for (std::size_t j = 0; j < window_options.bias_regressors.size(); ++j) {
          const Eigen::Vector3d k = r.calibration.value.segment<3>(regressors_at + 3 * static_cast<Eigen::Index>(j));
          const std::vector<double>& values = options.stage_regressors[j].values;
          for (Eigen::Index t = 0; t < h_model.cols(); ++t) h_model.col(t) += k * values[static_cast<std::size_t>(t)];
        }
        const Eigen::Matrix3Xd e = h_measured_nT.leftCols(static_cast<Eigen::Index>(trial_count)) - h_model;
        const Eigen::Vector3d bias = e.leftCols(static_cast<Eigen::Index>(count)).rowwise().mean();
        // The extrapolation may drift by 3 σ_w, or, once everything is free, by a small fraction
        // of the signal (a phase error of ~0.1 rad, well inside the basin of the next fit) when
        // the noise is far below the signal: a 3σ rule alone would crawl at ×1.15 per step on
        // quiet data. A fit with parameters still held (p = 0; at the first step also A = I and
        // λ, μ of the grid) departs from the data systematically, not by a phase drift of the
        // right motion, so its extrapolation says little about the next fit's basin: on a slow
        // rotator whose rate the magnetic torque changes within the window (0.013 deg/s growing
        // ×5 over 26 min), its 0.1-signal horizon put the next window where every candidate lost
        // the track.
        const double signal_ms = session.variance_sum(count) / (3.0 * static_cast<double>(count));
        const double drift_ms =
            level >= kMaxLevel ? kHorizonSignalFraction * kHorizonSignalFraction * signal_ms : 0.0;
        const double limit = std::max(9.0 * r.phi_nT2 / (3.0 * static_cast<double>(count)), drift_ms);
        double horizon = trial;
        constexpr std::size_t kRun = 5;
        for (std::size_t k = count; k + kRun <= trial_count; ++k) {
          double mean_square = 0.0;
          for (std::size_t j = k; j < k + kRun; ++j) {
            mean_square += (e.col(static_cast<Eigen::Index>(j)) - bias).squaredNorm() / (3.0 * kRun);
          }
          if (mean_square > limit) {
            horizon = times_s[k];
            break;
          }
        }
        next_window[ci] = snap(std::clamp(horizon, 1.15 * c.window_s, trial));
      } catch (const NumericalError&) {
        c.score = kInf;
      }
    });
    // Keep the best (with their planned next windows).
    std::vector<std::size_t> order(candidates.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t x, std::size_t y) { return candidates[x].score < candidates[y].score; });
    // While windows are short many candidates explain them equally well: keep every one within a
    // factor 2 of the best score (at least dynamic_keep, at most 4 dynamic_keep; 3 dynamic_keep
    // after the first step whatever their scores).
    const double best_score = candidates[order.front()].score;
    // Φ on a prefix of the session is a lower bound of Φ on the whole session in the same basin,
    // so a candidate whose Φ on its window already exceeds the best finished one's is dropped.
    double best_finished_phi = kInf;
    for (const Candidate& c : candidates) {
      if (c.finished) best_finished_phi = std::min(best_finished_phi, c.phi);
    }
    const std::size_t at_least = static_cast<std::size_t>(s == 0 ? 3 * options.dynamic_keep : options.dynamic_keep);
    const std::size_t at_most = static_cast<std::size_t>(4 * options.dynamic_keep);
    std::vector<Candidate> kept;
    std::vector<double> kept_next;
    for (std::size_t i : order) {
      if (!std::isfinite(candidates[i].score) || kept.size() >= at_most) continue;
      if (!candidates[i].finished && candidates[i].phi > best_finished_phi) continue;
      if (kept.size() >= at_least && candidates[i].score > 2.0 * best_score) continue;
      bool duplicate = false;
      for (const auto& k : kept) duplicate = duplicate || same_solution(k, candidates[i]);
      if (duplicate) continue;
      kept.push_back(candidates[i]);
      kept_next.push_back(next_window[i]);
    }
    candidates = std::move(kept);
    next_window = std::move(kept_next);
    if (candidates.empty()) throw NumericalError("global search: every candidate failed in the dynamic stage");
    // The loss is judged against the best leader so far, not only the previous one: a slow
    // creep (×1.1-1.2 per step) never trips a step-to-step ratio until no variant can return to
    // the noise. Variants start from the previous leader and, if it is another, the best one.
    if (s > kMaxLevel && std::isfinite(leader_before.phi) &&
        (!best_leader || residual_variance(leader_before) < residual_variance(*best_leader)))
      best_leader = leader_before;
    if (best_leader && reseeds < kMaxReseeds && candidates.front().window_s > leader_before.window_s &&
        residual_variance(candidates.front()) > kTrackLossRatio * residual_variance(*best_leader)) {
      ++reseeds;
      const double window = candidates.front().window_s;
      reseed.emplace_back(leader_before, window);
      if (best_leader->window_s != leader_before.window_s) reseed.emplace_back(*best_leader, window);
      result.log.push_back(fmt::format("step {}: track loss (residual variance ×{:.2f} the best so far), re-seeding "
                                       "from the {:.0f} s fit{}",
                                       s + 1, residual_variance(candidates.front()) / residual_variance(*best_leader),
                                       leader_before.window_s,
                                       reseed.size() > 1 ? fmt::format(" and the {:.0f} s one", best_leader->window_s) : ""));
    }
    result.log.push_back(fmt::format("step {}: {} fits, {} kept, best window {:.0f} s, unexplained variance {:.4g}, "
                                     "Φ {:.6g} nT²",
                                     s + 1, fits, candidates.size(), candidates.front().window_s,
                                     candidates.front().score, candidates.front().phi));
    bool done = level >= kMaxLevel;
    for (const Candidate& c : candidates) done = done && c.window_s >= session.span;
    if (done) break;
  }
  report("done", 1.0);
  for (const Candidate& c : candidates) {
    GlobalSearchCandidate out;
    out.guess = c.guess;
    out.phi_nT2 = c.phi;
    out.sigma_nT = std::sqrt(c.phi / std::max(1.0, 3.0 * static_cast<double>(n) - kSearchParameters - 3.0));
    out.converged = c.converged;
    result.finalists.push_back(out);
  }
  result.guess = candidates.front().guess;
  result.phi_nT2 = candidates.front().phi;
  return result;
}

}  // namespace magrec
