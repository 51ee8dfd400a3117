// The global search in three named stages — rate_candidates (spectrum and chords), kinematic_stage
// (closed-form attitudes over body rates, polished), continuation (dynamic fits over growing
// windows from a (λ, μ) grid) — sharing one pruning routine (prune) whose thresholds are the
// fields of GlobalSearchPolicy. Units: s since t1, nT (D), rad/s. See global_search.hpp and
// docs/estimation.md.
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
// Family ids of kinematic candidates kept unpolished (the polish moved |ω| too far) start here.
constexpr int kUnpolishedFamily = 1000;

struct Candidate {
  InitialGuess guess;
  double phi = kInf;           // Φ on the candidate's current window
  double score = kInf;         // Φ / (the data's variance about their mean on that window): comparable across windows
  double window_s = 0.0;       // its current window [t1, t1 + window_s]
  double next_window_s = 0.0;  // continuation: the window of its next fit
  bool converged = false;
  bool finished = false;   // fitted on the whole session with everything free: never refitted
  bool retreated = false;  // its last fit was rejected: back to the previous one, a shorter step next
  int family = 0;          // kinematic stage: which rate estimate it came from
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

bool same_solution(const Candidate& a, const Candidate& b, const GlobalSearchPolicy& policy) {
  const double omega_scale = std::max(a.guess.state.omega_body_rad_s.norm(), 1e-5);
  return attitude_angle(a.guess.state.q_body_to_teme, b.guess.state.q_body_to_teme) < policy.same_attitude_rad &&
         (a.guess.state.omega_body_rad_s - b.guess.state.omega_body_rad_s).norm() <
             policy.same_rate_fraction * omega_scale &&
         std::abs(a.guess.parameters.lambda - b.guess.parameters.lambda) < policy.same_inertia_ratio &&
         std::abs(a.guess.parameters.mu - b.guess.parameters.mu) < policy.same_inertia_ratio;
}

// Which candidates prune() keeps, best score first (index breaks ties), failures (non-finite
// score) and duplicates of a better one (same_solution) always dropped.
struct PruneRule {
  std::size_t at_least = 0;                                       // kept whatever their scores
  std::size_t at_most = std::numeric_limits<std::size_t>::max();  // never more (but every_family)
  double score_ratio = kInf;  // beyond at_least, only those within this factor of the best score
  double phi_bound = kInf;    // an unfinished candidate with Φ above this is dropped
  // Then the best of each family not yet represented joins: scores on windows of different
  // lengths are only roughly comparable, and a strongly nutating fast rotator is poorly explained
  // by a constant rate, so no rate estimate is dropped before the dynamic stage.
  bool every_family = false;
};

// The one pruning routine of the search (both stages).
void prune(std::vector<Candidate>& c, const PruneRule& rule, const GlobalSearchPolicy& policy) {
  std::vector<std::size_t> order(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return c[x].score < c[y].score; });
  std::vector<Candidate> kept;
  auto duplicate = [&](const Candidate& x) {
    bool d = false;
    for (const auto& k : kept) d = d || same_solution(k, x, policy);
    return d;
  };
  const double best_score = order.empty() ? kInf : c[order.front()].score;
  for (std::size_t i : order) {
    if (!std::isfinite(c[i].score) || kept.size() >= rule.at_most) continue;
    if (!c[i].finished && c[i].phi > rule.phi_bound) continue;
    if (kept.size() >= rule.at_least && std::isfinite(rule.score_ratio) && c[i].score > rule.score_ratio * best_score)
      continue;
    if (!duplicate(c[i])) kept.push_back(c[i]);
  }
  if (rule.every_family) {
    for (std::size_t i : order) {
      bool present = false;
      for (const auto& k : kept) present = present || k.family == c[i].family;
      if (!present && std::isfinite(c[i].score) && !duplicate(c[i])) kept.push_back(c[i]);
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
// The degrees of freedom of the search's fits: all but ε, ε̇ (the search has no torque).
constexpr double kSearchParameters = kNumFitParameters - 2;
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

// What every stage needs: the session, the options, the user's fixed set and the values the
// search starts from, and the progress report.
struct SearchContext {
  const Environment& environment;
  const ForwardModelFactory& factory;
  const GlobalSearchOptions& options;
  const GlobalSearchPolicy& policy;
  SearchSession session;
  FitOptions search_fit;                       // defaults with the user's fixed set (no torque)
  std::array<bool, kNumFitParameters> held{};  // the user's fixed set, and ε, ε̇ (no torque in the search)
  ModelParameters base_params;                 // user-fixed values, defaults (A = I, p = 0) elsewhere
  std::vector<std::pair<double, double>> lambda_mu_grid;  // the (λ, μ) starts, given what is fixed
  int threads = 1;
  std::function<void(const std::string&, double)> report;
  GlobalSearchResult& result;

  // The fit options of a search stage: `free` minus what the user fixed, the stage's iteration
  // budget, no covariance, no robust loss and no coarse first phase. The stages' fits start near
  // their minima (continuation) and count iterations against a budget: with the coarse phase,
  // iss_1p9dps_5h_creep's search took 14.7 s instead of 6.2 and iss_0p01dps_12h_other_axis's
  // 29.2 s instead of 16.2 (Release).
  FitOptions stage_options(const FixedParameters& fixed) const {
    FitOptions o = search_fit;
    o.fixed = fixed;
    o.max_iterations = policy.max_iterations_per_stage;
    o.compute_covariance = false;
    o.robust_loss = RobustLoss::kNone;
    o.coarse_tolerance_factor = 1.0;
    return o;
  }
  // A model over the first `count` samples.
  std::vector<double> prefix(std::size_t count) const {
    return std::vector<double>(session.t.begin(), session.t.begin() + static_cast<std::ptrdiff_t>(count));
  }
};

// Candidate rates of one first window: each magnitude × the direction set, or direct estimates.
struct RateGroup {
  double window_s;
  std::vector<Eigen::Vector3d> omegas;
  int family;  // 0: no or slow rotation; then one per spectral peak; then the chord estimates
};

// Stage 1, rate candidates. The field's own variation along the orbit has the same spectral power
// in any constant attitude (power summed over components is rotation invariant), so the power the
// rotation adds is the excess of the measured spectrum over the TEME field's. Slow modulations of
// the body-frame field (nutation, the orbit) put broad power at low rates; weighting by rate² (the
// spectrum of the field's time derivative) brings out the rotation lines. Peaks of both the
// weighted and the plain excess spectrum are tried, each at 0.9, 1 and 1.1 of its rate, with no
// rotation and two slow ones, and direct "chord" estimates from the first samples (fast rotation,
// coarse sampling: where a grid of directions would have to be very fine).
std::vector<RateGroup> rate_candidates(SearchContext& ctx) {
  const SearchSession& session = ctx.session;
  const GlobalSearchPolicy& policy = ctx.policy;
  const std::vector<double>& times_s = session.t;
  ctx.report("rate spectrum", 0.0);
  const double max_rate = std::min(std::numbers::pi / session.dt, 150.0 * std::numbers::pi / 180.0);
  const double min_rate = 2.0 * std::numbers::pi / session.span;
  RateSpectrum spectrum = rate_spectrum(times_s, session.h, min_rate, max_rate);
  const RateSpectrum field_spectrum = rate_spectrum(times_s, session.field, min_rate, max_rate);
  for (std::size_t k = 0; k < spectrum.amplitude_nT2.size(); ++k) {
    spectrum.amplitude_nT2[k] -= field_spectrum.amplitude_nT2[k];
  }
  RateSpectrum weighted = spectrum;
  for (std::size_t k = 0; k < weighted.amplitude_nT2.size(); ++k) {
    weighted.amplitude_nT2[k] *= weighted.rate_rad_s[k] * weighted.rate_rad_s[k];
  }
  std::vector<RatePeak> peaks = rate_spectrum_peaks(weighted, policy.rate_peaks);
  for (const RatePeak& p : rate_spectrum_peaks(spectrum, std::max(1, policy.rate_peaks / 2))) {
    bool known = false;
    for (const RatePeak& q : peaks) known = known || std::abs(std::log(p.rate_rad_s / q.rate_rad_s)) < 0.05;
    if (!known) peaks.push_back(p);
  }

  const double slow_window = std::min(session.span, std::max(40.0 * session.dt, 1200.0));
  std::vector<RateGroup> groups;
  const std::vector<Eigen::Vector3d> directions = sphere_directions(policy.directions, ctx.options.seed);
  auto add_group = [&](double magnitude, double window, int family) {
    RateGroup g{window, {}, family};
    if (magnitude == 0.0) g.omegas.push_back(Eigen::Vector3d::Zero());
    else
      for (const auto& d : directions) g.omegas.push_back(magnitude * d);
    groups.push_back(std::move(g));
  };
  add_group(0.0, slow_window, 0);
  for (double turn_angle : {0.5, 1.5}) add_group(turn_angle / slow_window, slow_window, 0);
  int family = 0;
  for (const RatePeak& p : peaks) {
    if (!(p.amplitude_nT2 > 0.0)) continue;
    ctx.result.rate_candidates_rad_s.push_back(p.rate_rad_s);
    const double window = first_window(session, p.rate_rad_s, policy.first_window_turns, slow_window);
    ++family;
    for (double f : {0.9, 1.0, 1.1}) add_group(f * p.rate_rad_s, window, family);
  }
  for (std::size_t count : {8, 16, 32}) {
    if (count > times_s.size()) break;
    const Eigen::Vector3d omega = chord_rate_estimate(times_s, session.h, count);
    const double rate = omega.norm();
    if (!(rate > 0.0)) continue;
    RateGroup g{first_window(session, rate, policy.first_window_turns, slow_window), {}, family + 1};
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
  ctx.result.log.push_back(
      fmt::format("rate spectrum: {} peaks ({} deg/s)", ctx.result.rate_candidates_rad_s.size(), [&] {
        std::string text;
        for (double r : ctx.result.rate_candidates_rad_s)
          text += fmt::format("{}{:.4g}", text.empty() ? "" : ", ", r * 180.0 / std::numbers::pi);
        return text;
      }()));
  return groups;
}

// Stage 2, kinematic. Every candidate rate of a group, on the group's window (decimated to
// policy.kinematic_samples), gets its attitude and bias in closed form (kinematic_start.hpp:
// rigid rotation at a constant body rate, A = I); the best of each group and then of all (with
// every family represented) are polished by the local fit with the kinematic model on every
// sample of their windows. A polish that moves |ω| far from its rate estimate (a strongly
// nutating fast rotator is poorly explained by a constant rate over a turn, and the local fit
// slides to a slow compromise) does not replace the closed-form candidate: both go on, the
// unpolished one as a family of its own.
std::vector<Candidate> kinematic_stage(SearchContext& ctx, const std::vector<RateGroup>& groups) {
  const SearchSession& session = ctx.session;
  const GlobalSearchPolicy& policy = ctx.policy;
  const auto keep = static_cast<std::size_t>(policy.kinematic_keep);
  ctx.report("kinematic grid", 0.02);
  std::vector<Candidate> grid;
  for (const RateGroup& g : groups) {
    const std::size_t count = session.count_within(g.window_s);
    const std::size_t stride = std::max<std::size_t>(1, count / static_cast<std::size_t>(policy.kinematic_samples));
    std::vector<double> sub_t;
    std::vector<Eigen::Index> pick;
    for (std::size_t k = 0; k < count; k += stride) {
      pick.push_back(static_cast<Eigen::Index>(k));
      sub_t.push_back(session.t[k]);
    }
    Eigen::Matrix3Xd sub_h(3, static_cast<Eigen::Index>(pick.size())),
        sub_field(3, static_cast<Eigen::Index>(pick.size()));
    for (std::size_t i = 0; i < pick.size(); ++i) {
      sub_h.col(static_cast<Eigen::Index>(i)) = session.h.col(pick[i]);
      sub_field.col(static_cast<Eigen::Index>(i)) = session.field.col(pick[i]);
    }
    const Eigen::Vector3d mean = sub_h.rowwise().mean();
    const double variance = std::max((sub_h.colwise() - mean).squaredNorm(), 1e-300);
    std::vector<Candidate> part(g.omegas.size());
    detail::parallel_for(static_cast<int>(g.omegas.size()), ctx.threads, [&](int i) {
      const auto k = static_cast<std::size_t>(i);
      const KinematicStart s = kinematic_start(sub_t, sub_h, sub_field, g.omegas[k]);
      part[k].guess.state.omega_body_rad_s = g.omegas[k];
      part[k].guess.state.q_body_to_teme = s.q_body_to_teme;
      part[k].guess.parameters = ctx.base_params;
      part[k].phi = s.phi_nT2;
      part[k].score = s.phi_nT2 / variance;
      part[k].window_s = g.window_s;
      part[k].family = g.family;
    });
    prune(part, PruneRule{keep, keep}, policy);
    grid.insert(grid.end(), part.begin(), part.end());
  }
  const std::size_t grid_size = grid.size();
  prune(grid, PruneRule{3 * keep, 3 * keep, kInf, kInf, true}, policy);

  const std::vector<Candidate> unpolished = grid;
  const FitOptions kin_options = ctx.stage_options(FixedParameters::parse("p,inertia,device"));
  ctx.report("kinematic refinement", 0.08);
  detail::parallel_for(static_cast<int>(grid.size()), ctx.threads, [&](int i) {
    Candidate& c = grid[static_cast<std::size_t>(i)];
    const std::size_t count = session.count_within(c.window_s);
    const KinematicModel kinematic(ctx.environment, ctx.prefix(count));
    try {
      const FitResult r = fit(kinematic, session.h.leftCols(static_cast<Eigen::Index>(count)), c.guess, kin_options);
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
    if (before > 0.0 && !(std::abs(after / before - 1.0) <= policy.polish_rate_change)) {
      Candidate kept = unpolished[i];
      kept.family += kUnpolishedFamily;
      grid.push_back(kept);
    }
  }
  prune(grid, PruneRule{keep, keep, kInf, kInf, true}, policy);
  if (grid.empty()) throw NumericalError("global search: no kinematic candidate could be evaluated");
  ctx.result.log.push_back(
      fmt::format("kinematic stage: {} rate candidates, best {:.3g} deg/s, unexplained variance {:.3g} "
                  "on {:.0f} s",
                  grid_size, grid.front().guess.state.omega_body_rad_s.norm() * 180.0 / std::numbers::pi,
                  grid.front().score, grid.front().window_s));
  return grid;
}

// The variants of a candidate that re-try its neighbourhood, all starting on `window`.
// Misaligned: rotating the principal axes against the device by a small rotation a (A' = A Exp(a),
// Q' = Q ∘ exp(a), ω' = Exp(a)ᵀ ω, p' = Exp(a)ᵀ p, same moments) leaves the device-frame kinematics
// unchanged; only the dynamics tells the hypotheses apart, and only over long windows. Rate-scaled:
// |ω| × policy.rate_variants (on windows shorter than the nutation period neighbouring minima
// differ in |ω| by a few per cent).
std::vector<Candidate> variants_of(const Candidate& base, double window, bool misalignment, bool rate,
                                   const GlobalSearchPolicy& policy) {
  std::vector<Candidate> out;
  if (misalignment) {
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        Eigen::Vector3d a = Eigen::Vector3d::Zero();
        a[axis] = sign * policy.misalignment_variant_rad;
        const Eigen::Matrix3d turn = rotation_matrix_from_vector(a);
        Candidate v = base;
        v.finished = false;
        const Eigen::Matrix3d device = device_matrix(base.guess.parameters.gamma_rad, base.guess.parameters.alpha_rad,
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
        v.next_window_s = window;
        v.phi = kInf;  // not fitted yet: no earlier fit to retreat to
        out.push_back(v);
      }
    }
  }
  if (rate) {
    for (double f : policy.rate_variants) {
      Candidate v = base;
      v.finished = false;
      v.guess.state.omega_body_rad_s *= f;
      v.next_window_s = window;
      v.phi = kInf;
      out.push_back(v);
    }
  }
  return out;
}

// σ² per component of a fit with Φ = phi_nT2 on the window [t1, t1 + window_s], its degrees of
// freedom removed: what the track-loss and step-rejection rules compare.
double residual_variance(const SearchSession& session, double phi_nT2, double window_s) {
  const double dof = 3.0 * static_cast<double>(session.count_within(window_s)) - kSearchParameters - 3.0;
  return phi_nT2 / std::max(1.0, dof);
}

// One continuation fit of `c` on its next window with the free set of `level` (options built by
// the caller), and where its extrapolation stops explaining the data: c.next_window_s.
void continue_candidate(const SearchContext& ctx, Candidate& c, int level, bool may_relabel, bool may_retreat,
                        const FitOptions& stage_options) {
  c.retreated = false;
  const Candidate before = c;
  const SearchSession& session = ctx.session;
  const GlobalSearchPolicy& policy = ctx.policy;
  const std::vector<double>& times_s = session.t;
  const double growth = std::max(policy.min_window_growth, policy.window_growth);
  auto snap = [&](double w) {
    return w >= policy.snap_to_span * session.span ? session.span : std::min(w, session.span);
  };
  c.window_s = c.next_window_s;
  const std::size_t count = session.count_within(c.window_s);
  try {
    const std::unique_ptr<ForwardModel> model = ctx.factory(ctx.prefix(count));
    FitOptions window_options = stage_options;
    if (level >= kMaxLevel) {
      for (const BiasRegressor& b : ctx.options.stage_regressors)
        window_options.bias_regressors.push_back(BiasRegressor{
            b.name, b.unit,
            std::vector<double>(b.values.begin(), b.values.begin() + static_cast<std::ptrdiff_t>(count))});
    }
    const FitResult r = fit(*model, session.h.leftCols(static_cast<Eigen::Index>(count)), c.guess, window_options);
    c.guess.state = r.initial_state;
    c.guess.parameters = r.parameters;
    // A calibrated continuation can end with S a 180° turn of the device axes (two negative
    // eigenvalues): the same Φ with A turned back and S near I, which the final fit, started
    // without a calibration, needs (SUCHAI-3 15:20-15:50: from the turned A it ran to 1261 nT).
    if (const std::optional<InitialGuess> turned = turned_device_start(r)) c.guess.parameters = turned->parameters;
    if (level >= 1 && may_relabel) canonicalise_body_frame(c.guess.state, c.guess.parameters);
    c.phi = r.phi_nT2;
    c.score = r.phi_nT2 / session.variance_sum(count);
    c.converged = r.converged;
    c.next_window_s = c.window_s;
    // Step rejection: a fit whose residual variance grew far more than its window's on the
    // candidate's own previous fit (same free set) has left the basin it was following, which a
    // shorter step keeps (SUCHAI-3 15:00-15:30: a jump from 770 s to the whole 1800 s lost the
    // motion, σ 353 → 889 nT). The candidate goes back to its previous fit with a step of the
    // square root of the growth, down to retreat_min_growth.
    if (may_retreat && std::isfinite(before.phi) && c.window_s > policy.retreat_min_growth * before.window_s) {
      if (residual_variance(session, c.phi, c.window_s) >
          policy.retreat_variance_ratio * residual_variance(session, before.phi, before.window_s)) {
        const double shorter = std::min(session.span, before.window_s * std::sqrt(c.window_s / before.window_s));
        c = before;
        c.next_window_s = shorter;
        c.retreated = true;
        return;
      }
    }
    if (c.window_s >= session.span) {
      c.finished = level >= kMaxLevel;
      return;
    }
    // Where does the fitted motion stop explaining the data?
    const double trial = snap(growth * c.window_s);
    const std::size_t trial_count = session.count_within(trial);
    const std::unique_ptr<ForwardModel> longer = ctx.factory(ctx.prefix(trial_count));
    Eigen::Matrix3Xd h_model;
    longer->predict(c.guess.state, c.guess.parameters, h_model, nullptr);
    h_model = r.calibration.matrix * h_model;  // S = I but in a calibrated continuation
    const auto regressors_at =
        static_cast<Eigen::Index>(r.calibration.terms.size() - 3 * window_options.bias_regressors.size());
    for (std::size_t j = 0; j < window_options.bias_regressors.size(); ++j) {
      const Eigen::Vector3d k = r.calibration.value.segment<3>(regressors_at + 3 * static_cast<Eigen::Index>(j));
      const std::vector<double>& values = ctx.options.stage_regressors[j].values;
      for (Eigen::Index t = 0; t < h_model.cols(); ++t) h_model.col(t) += k * values[static_cast<std::size_t>(t)];
    }
    const Eigen::Matrix3Xd e = session.h.leftCols(static_cast<Eigen::Index>(trial_count)) - h_model;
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
        level >= kMaxLevel ? policy.horizon_signal_fraction * policy.horizon_signal_fraction * signal_ms : 0.0;
    const double limit = std::max(
        policy.horizon_sigmas * policy.horizon_sigmas * r.phi_nT2 / (3.0 * static_cast<double>(count)), drift_ms);
    double horizon = trial;
    const auto run = static_cast<std::size_t>(policy.horizon_run);
    for (std::size_t k = count; k + run <= trial_count; ++k) {
      double mean_square = 0.0;
      for (std::size_t j = k; j < k + run; ++j) {
        mean_square += (e.col(static_cast<Eigen::Index>(j)) - bias).squaredNorm() / (3.0 * static_cast<double>(run));
      }
      if (mean_square > limit) {
        horizon = times_s[k];
        break;
      }
    }
    c.next_window_s = snap(std::clamp(horizon, policy.min_window_growth * c.window_s, trial));
  } catch (const NumericalError&) {
    c.score = kInf;
  }
}

// Stage 3, continuation: every kinematic candidate × the (λ, μ) grid is fitted with the dynamic
// model over windows that grow to where its motion stops explaining the data. At step s every
// candidate is fitted on its window [t1, t1 + w] with the free set of level min(s, 2) (attitude
// and ω; + λ, μ, device angles; + p), then pruned (within keep_score_ratio of the best, Φ below
// the best finished). A candidate fitted on the whole span with everything free is finished
// (never refitted). The leader's neighbourhood is re-tried by variants: misaligned ones whenever
// its window has grown misalignment_scan_growth-fold (the axes of a fast rotator fitted on short
// windows can lock into a compensating wrong solution), and misaligned and rate-scaled ones after
// a track loss (its residual variance, which should stay at the noise, above track_loss_ratio ×
// the best leader's so far). The search ends when every candidate is finished.
std::vector<Candidate> continuation(SearchContext& ctx, const std::vector<Candidate>& kinematic) {
  const SearchSession& session = ctx.session;
  const GlobalSearchPolicy& policy = ctx.policy;
  std::vector<Candidate> candidates;
  for (const Candidate& k : kinematic) {
    for (const auto& [lambda, mu] : ctx.lambda_mu_grid) {
      Candidate c = k;
      c.guess.parameters = ctx.base_params;
      if (!ctx.held[kLambda]) c.guess.parameters.lambda = lambda;
      if (!ctx.held[kMu]) c.guess.parameters.mu = mu;
      clamp_inertia_ratios(c.guess.parameters.lambda, c.guess.parameters.mu);
      c.next_window_s = c.window_s;
      candidates.push_back(c);
    }
  }
  const double first_min = [&] {
    double w = session.span;
    for (const Candidate& c : candidates) w = std::min(w, c.window_s);
    return w;
  }();
  // The 24 equivalent labellings of the principal axes are reduced to the acute-angle one
  // (body_frame_convention.hpp) unless the user fixed a parameter the relabelling would change:
  // the user's own set (ctx.held also holds ε, ε̇, which the search leaves out).
  const bool may_relabel = relabelling_allowed(ctx.search_fit.fixed);
  const std::array<bool, kNumFitParameters>& held = ctx.held;
  const bool scan_misalignment = !held[kGamma] && !held[kAlpha] && !held[kBeta];
  const bool scan_rate = !held[kOmega1] && !held[kOmega2] && !held[kOmega3];
  auto add_variants = [&](const Candidate& base, double window, bool misalignment, bool rate) {
    std::vector<Candidate> v = variants_of(base, window, misalignment, rate, policy);
    candidates.insert(candidates.end(), v.begin(), v.end());
  };
  auto variance = [&](const Candidate& c) { return residual_variance(session, c.phi, c.window_s); };
  int reseeds = 0;
  std::optional<Candidate> best_leader;              // the leader with the lowest residual variance so far
  std::vector<std::pair<Candidate, double>> reseed;  // bases, window
  double last_scan_window = 0.0;
  for (int s = 0; s < policy.max_steps; ++s) {
    const int level = std::min(s, kMaxLevel);
    if (!reseed.empty()) {
      for (const auto& [base, window] : reseed) add_variants(base, window, scan_misalignment, scan_rate);
      reseed.clear();
    } else if (scan_misalignment && level >= kMaxLevel && candidates.front().window_s < session.span &&
               candidates.front().window_s >= policy.misalignment_scan_growth * last_scan_window) {
      last_scan_window = candidates.front().window_s;
      const Candidate leader = candidates.front();  // a copy: add_variants may reallocate
      add_variants(leader, std::max(leader.window_s, leader.next_window_s), true, false);
    }
    const Candidate leader_before = candidates.front();
    const double best_window = candidates.front().window_s;
    ctx.report(
        fmt::format("dynamic fit, step {} ({} candidates, window {:.0f} s)", s + 1, candidates.size(), best_window),
        0.1 + 0.9 * std::log(best_window / first_min) / std::max(1e-9, std::log(session.span / first_min)));
    FitOptions stage_options = ctx.stage_options(fixed_for(free_set_of_step(level), held));
    // The continuation was tuned with the solver in (λ, μ); the (k1, k3) coordinates straighten
    // the final fit's valley but change which basin short windows fall into (measured: the
    // recovery case sso_0p013dps_torqued is lost with them), so the stages keep (λ, μ).
    stage_options.inertia_in_k1_k3 = false;
    if (level >= kMaxLevel) stage_options.calibration = ctx.options.stage_calibration;
    std::size_t fits = 0;
    for (const Candidate& c : candidates) fits += c.finished ? 0 : 1;
    detail::parallel_for(static_cast<int>(candidates.size()), ctx.threads, [&](int i) {
      Candidate& c = candidates[static_cast<std::size_t>(i)];
      if (!c.finished) continue_candidate(ctx, c, level, may_relabel, s > kMaxLevel, stage_options);
    });
    std::size_t retreated = 0;
    for (const Candidate& c : candidates) retreated += c.retreated ? 1 : 0;
    double best_finished_phi = kInf;
    for (const Candidate& c : candidates) {
      if (c.finished) best_finished_phi = std::min(best_finished_phi, c.phi);
    }
    const auto keep = static_cast<std::size_t>(policy.dynamic_keep);
    prune(candidates,
          PruneRule{s == 0 ? 3 * keep : keep, static_cast<std::size_t>(policy.keep_at_most_factor) * keep,
                    policy.keep_score_ratio, best_finished_phi},
          policy);
    if (candidates.empty()) throw NumericalError("global search: every candidate failed in the dynamic stage");
    // The loss is judged against the best leader so far, not only the previous one: a slow
    // creep (×1.1-1.2 per step) never trips a step-to-step ratio until no variant can return to
    // the noise. Variants start from the previous leader and, if it is another, the best one.
    if (s > kMaxLevel && std::isfinite(leader_before.phi) &&
        (!best_leader || variance(leader_before) < variance(*best_leader)))
      best_leader = leader_before;
    if (best_leader && reseeds < policy.max_reseeds && candidates.front().window_s > leader_before.window_s &&
        variance(candidates.front()) > policy.track_loss_ratio * variance(*best_leader)) {
      ++reseeds;
      const double window = candidates.front().window_s;
      reseed.emplace_back(leader_before, window);
      if (best_leader->window_s != leader_before.window_s) reseed.emplace_back(*best_leader, window);
      ctx.result.log.push_back(
          fmt::format("step {}: track loss (residual variance ×{:.2f} the best so far), re-seeding "
                      "from the {:.0f} s fit{}",
                      s + 1, variance(candidates.front()) / variance(*best_leader), leader_before.window_s,
                      reseed.size() > 1 ? fmt::format(" and the {:.0f} s one", best_leader->window_s) : ""));
    }
    ctx.result.log.push_back(fmt::format(
        "step {}: {} fits{}, {} kept, best window {:.0f} s, unexplained variance {:.4g}, "
        "Φ {:.6g} nT²",
        s + 1, fits, retreated ? fmt::format(" ({} retreated to a shorter step)", retreated) : std::string(),
        candidates.size(), candidates.front().window_s, candidates.front().score, candidates.front().phi));
    bool done = level >= kMaxLevel;
    for (const Candidate& c : candidates) done = done && c.window_s >= session.span;
    if (done) break;
  }
  return candidates;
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
  GlobalSearchResult result;
  double reported = 0.0;  // the fraction never goes back, even when the leading candidate changes
  SearchContext ctx{environment,
                    factory,
                    options,
                    options.policy,
                    SearchSession{times_s, h_measured_nT, Eigen::Matrix3Xd(3, static_cast<Eigen::Index>(n))},
                    FitOptions{},
                    {},
                    {},
                    {},
                    std::max(1, options.threads),
                    [&](const std::string& stage, double fraction) {
                      reported = std::max(reported, std::clamp(fraction, 0.0, 1.0));
                      if (options.progress) options.progress(stage, reported);
                    },
                    result};
  // The search runs without a constant torque (ε held at 0 and no torque axis): only the final
  // fit (reconstruct()) frees it, from the search's answer.
  ctx.search_fit.fixed = options.fixed;
  ctx.search_fit.fixed.by_name.erase("epsilon");
  ctx.search_fit.fixed.by_name.erase("epsilon_rate");
  ctx.held = fit_fixed_mask(ctx.search_fit.fixed, 0, false);
  RotationalState base_state;
  ctx.search_fit.fixed.apply(base_state, ctx.base_params);
  // One of λ, μ fixed: the other starts inside the physical range the fixed one leaves (λ = 3.5
  // with the default μ = 0 is not a body).
  ctx.lambda_mu_grid = lambda_mu_grid_given_fixed(
      ctx.held[kLambda] ? std::optional<double>(ctx.base_params.lambda) : std::nullopt,
      ctx.held[kMu] ? std::optional<double>(ctx.base_params.mu) : std::nullopt,
      options.policy.lambda_mu_grid.empty() ? default_lambda_mu_grid() : options.policy.lambda_mu_grid);
  if (!inertia_ratios_physical(ctx.base_params.lambda, ctx.base_params.mu))
    std::tie(ctx.base_params.lambda, ctx.base_params.mu) = ctx.lambda_mu_grid[ctx.lambda_mu_grid.size() / 2];

  SearchSession& session = ctx.session;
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

  const std::vector<RateGroup> groups = rate_candidates(ctx);
  const std::vector<Candidate> kinematic = kinematic_stage(ctx, groups);
  const std::vector<Candidate> candidates = continuation(ctx, kinematic);
  ctx.report("done", 1.0);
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
