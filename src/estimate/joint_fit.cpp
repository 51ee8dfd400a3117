// The joint fit of several sessions with shared parameters: one Ceres problem with a residual
// block per session (fit()'s projected-residual cost) on its own blocks and the shared ones,
// sparse Cholesky of the arrow-shaped normal matrix, the sessions' models evaluated in parallel
// before each evaluation (or by JointFitOptions::predictor, e.g. on MPI ranks), and the joint
// covariance from the sessions' QR-compressed Jacobians.
// See joint_fit.hpp. Units: nT (device frame D), s since each session's t1, parameters.hpp.
#include "magrec/estimate/joint_fit.hpp"

#include <ceres/ceres.h>

#include <fmt/format.h>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <set>

#include "fit_problem.hpp"
#include "fit_statistics.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/text.hpp"
#include "magrec/estimate/covariance.hpp"
#include "parallel.hpp"
#include "projected_residual_cost.hpp"

namespace magrec {

// File-local helpers under a name of their own: the unity build compiles several sources of the
// library as one translation unit, where one anonymous namespace would be shared.
namespace joint_fit_internal {

using detail::EvaluationCache;
using detail::kNumScalarBlocks;
using Scalars = Eigen::Matrix<double, kNumScalarBlocks, 1>;
using Mask = std::array<bool, kNumFitParameters>;

constexpr std::size_t slot(int parameter_index) { return static_cast<std::size_t>(parameter_index - 3); }

// One session as the problem holds it. `values` are in (λ, μ); `solver` in the solver's
// coordinates (k3 in the λ slot when this session's own λ, μ are solved in (k3, μ)).
struct SessionState {
  std::string id;
  const ForwardModel* model = nullptr;
  const Eigen::Matrix3Xd* h = nullptr;
  Mask fixed{};             // shared and own, as this session's residual block sees them
  bool inertia_k3 = false;  // this session's residual block takes the λ slot as k3
  int torque_axis = 0;      // of its constant torque (ε is always a session's own parameter)
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  Scalars own = Scalars::Zero();  // own scalar blocks (solver coordinates); shared slots unused
  Eigen::VectorXd weights;
  LinearTermsSpec spec;  // its linear terms (its own regressors; no S when the calibration is shared)
  std::unique_ptr<EvaluationCache> cache = std::make_unique<EvaluationCache>();
};

struct Setup {
  Mask shared{};        // which of the 15 are shared (only p, λ, μ, γ, α, β can be)
  Mask shared_fixed{};  // shared and held
  bool shared_k3 = false;
  Scalars shared_solver = Scalars::Zero();              // shared scalar blocks (solver coordinates)
  LinearTermsSpec spec;                                 // the linear terms' options (the sessions' specs follow it)
  Calibration shared_calibration = Calibration::kNone;  // a calibration held in common
  Eigen::VectorXd calibration_entries;                  // its S entries (calibration_entry_names)
  std::vector<SessionState> sessions;
  int threads = 1;  // sessions evaluated in parallel
  int n_total = 0;
};

const std::array<std::string, 8>& shareable_names() {
  static const std::array<std::string, 8> names = {"p1", "p2", "p3", "lambda", "mu", "gamma", "alpha", "beta"};
  return names;
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The λ slot of a session's scalar vector in (λ, μ), from the solver's coordinates.
Scalars values_from_solver(Scalars x, bool k3) {
  if (k3) x[slot(kLambda)] = detail::lambda_from_k3(x[slot(kLambda)], x[slot(kMu)]);
  return x;
}

// The scalar blocks of session k, in solver coordinates, as its residual block reads them.
Scalars session_solver_scalars(const Setup& s, const SessionState& k) {
  Scalars x = k.own;
  for (int j = 3; j < kNumFitParameters; ++j)
    if (s.shared[static_cast<std::size_t>(j)]) x[slot(j)] = s.shared_solver[slot(j)];
  return x;
}

Setup build_setup(const std::vector<JointSession>& sessions, const JointFitOptions& options) {
  const FitOptions& fo = options.fit;
  if (sessions.empty()) throw InputError("joint fit: no session");
  if (fo.robust_loss != RobustLoss::kNone)
    throw InputError(InputLocation{"", 0, "robust_loss"}, "a robust loss is not supported by the joint fit");
  if (!fo.priors.empty())
    throw InputError(InputLocation{"", 0, "prior"},
                     "priors are not supported by the joint fit (each session's own fit takes them)");
  if (fo.gyro)
    throw InputError(InputLocation{"", 0, "gyro"},
                     "the joint fit does not take a gyro as data (a session's own fit does)");
  if (fo.max_iterations < 0) throw InputError(InputLocation{"", 0, "max_iterations"}, "must be >= 0");
  Setup s;
  s.threads = std::max(1, options.threads);
  s.spec = LinearTermsSpec{fo.calibration, fo.bias_drift, fo.held_linear_terms, {}};
  if (!fo.bias_regressors.empty())
    throw InputError(InputLocation{"", 0, "bias_regressors"},
                     "the joint fit takes each session's bias regressors from JointSession::bias_regressors (their "
                     "values are per time of the session)");
  bool share_calibration = false;
  for (const std::string& item : options.shared) {
    const SharedParameters selection = parse_shared_parameters(item, "shared");
    for (int j : selection.indices) s.shared[static_cast<std::size_t>(j)] = true;
    share_calibration = share_calibration || selection.calibration;
  }
  if (share_calibration) {
    if (fo.calibration == Calibration::kNone)
      throw InputError(InputLocation{"", 0, "shared"},
                       "sharing the calibration needs a calibration mode (fit.calibration: scale, symmetric or full)");
    for (const auto& [name, value] : fo.held_linear_terms)
      if (is_calibration_entry_name(name))
        throw InputError(InputLocation{"", 0, "held_linear_terms"},
                         fmt::format("'{}' cannot be held when the calibration is shared", name));
    s.shared_calibration = fo.calibration;
    s.calibration_entries = identity_calibration_entries(fo.calibration);
    s.spec.calibration = Calibration::kNone;
  }
  const std::vector<std::string> entry_names = calibration_entry_names(s.shared_calibration);
  for (const auto& [name, value] : options.shared_initial) {
    const int j = fit_parameter_index(name);
    const auto entry = std::find(entry_names.begin(), entry_names.end(), name);
    if (entry != entry_names.end()) {
      if (!std::isfinite(value))
        throw InputError(InputLocation{"", 0, "shared_initial"}, fmt::format("'{}' must be finite", name));
      s.calibration_entries[entry - entry_names.begin()] = value;
      continue;
    }
    if (j < 0 || !s.shared[static_cast<std::size_t>(j)])
      throw InputError(InputLocation{"", 0, "shared_initial"}, fmt::format("'{}' is not a shared parameter", name));
    if (!std::isfinite(value))
      throw InputError(InputLocation{"", 0, "shared_initial"}, fmt::format("'{}' must be finite", name));
  }
  Mask global_fixed = fo.fixed.mask();
  // A full S absorbs the device rotation A: the device angles are held, as in fit().
  if (fo.calibration == Calibration::kFull) global_fixed[kGamma] = global_fixed[kAlpha] = global_fixed[kBeta] = true;
  for (int j = 0; j < kNumFitParameters; ++j) {
    const auto u = static_cast<std::size_t>(j);
    s.shared_fixed[u] = s.shared[u] && global_fixed[u];
  }

  // Each session's start: its guess with the held values applied.
  std::vector<RotationalState> states(sessions.size());
  std::vector<ModelParameters> params(sessions.size());
  std::set<std::string> ids;
  const std::vector<std::string> term_names = linear_term_names(s.spec);
  for (const auto& [name, value] : s.spec.held) {
    if (std::find(term_names.begin(), term_names.end(), name) == term_names.end() || !std::isfinite(value))
      throw InputError(InputLocation{"", 0, "held_linear_terms"},
                       fmt::format("'{}' is not a linear term of calibration '{}'{}, or its value is not finite", name,
                                   calibration_name(s.spec.calibration), s.spec.bias_drift ? " with drift" : ""));
  }
  int num_linear_total = 0;
  for (std::size_t k = 0; k < sessions.size(); ++k) {
    const JointSession& in = sessions[k];
    SessionState st;
    st.id = in.id.empty() ? fmt::format("s{}", k + 1) : in.id;
    if (!ids.insert(st.id).second)
      throw InputError(InputLocation{"", 0, "id"}, fmt::format("duplicate session id '{}'", st.id));
    if (!in.model) throw InputError(fmt::format("joint fit: session '{}' has no model", st.id));
    st.model = in.model.get();
    st.h = &in.h_measured_nT;
    const auto n = static_cast<Eigen::Index>(in.model->times_s().size());
    if (in.h_measured_nT.cols() != n)
      throw InputError(fmt::format("joint fit: session '{}': {} measurement columns for {} model times", st.id,
                                   in.h_measured_nT.cols(), n));
    if (!in.h_measured_nT.allFinite())
      throw InputError(fmt::format("joint fit: session '{}': the measurements contain a non-finite value", st.id));
    // A constant torque is each session's own: its axis from the options or the session's start.
    st.torque_axis = fit_torque_axis(fo.torque_axis, in.initial.parameters, st.id);
    const Mask own_fixed = in.fixed.mask();
    const bool torque_rate = fit_torque_rate(fo.torque_rate, st.torque_axis, in.initial.parameters, st.id);
    const Mask session_fixed = fit_fixed_mask(fo.fixed, st.torque_axis, torque_rate);
    (void)fit_fixed_mask(in.fixed, st.torque_axis, torque_rate);  // ε given a value without an axis
    for (int j = 0; j < kNumFitParameters; ++j) {
      const auto u = static_cast<std::size_t>(j);
      if (own_fixed[u] && s.shared[u])
        throw InputError(InputLocation{"", 0, "fix"},
                         fmt::format("session '{}': '{}' is shared; hold it for all sessions instead", st.id,
                                     fit_parameter_names()[u]));
      st.fixed[u] = global_fixed[u] || session_fixed[u] || own_fixed[u];
    }
    states[k] = in.initial.state;
    params[k] = in.initial.parameters;
    fo.fixed.apply(states[k], params[k]);
    in.fixed.apply(states[k], params[k]);
    FixedParameters held = fo.fixed;
    held.by_name.insert(in.fixed.by_name.begin(), in.fixed.by_name.end());
    start_torque_axis(params[k], st.torque_axis, in.initial.parameters.torque_axis, held);
    const double qn = states[k].q_body_to_teme.norm();
    if (!(qn > 0.0) || !std::isfinite(qn))
      throw InputError(InputLocation{"", 0, "quaternion"}, fmt::format("session '{}': not a valid quaternion", st.id));
    states[k].q_body_to_teme /= qn;
    st.weights = Eigen::VectorXd::Ones(n);
    st.spec = s.spec;
    st.spec.regressors = in.bias_regressors;
    for (const BiasRegressor& r : in.bias_regressors)
      if (static_cast<Eigen::Index>(r.values.size()) != n)
        throw InputError(fmt::format("joint fit: session '{}': bias regressor '{}' has {} values for {} times", st.id,
                                     r.name, r.values.size(), n));
    num_linear_total += static_cast<int>(linear_term_names(st.spec).size() - st.spec.held.size());
    s.n_total += static_cast<int>(n);
    s.sessions.push_back(std::move(st));
  }

  // Shared start values: the median of the sessions' (held values are then the same in all),
  // replaced by shared_initial and by a value given to hold.
  const std::size_t num_sessions = sessions.size();
  std::array<double, kNumFitParameters> shared_value{};
  std::vector<Eigen::Matrix<double, kNumFitParameters, 1>> packed(num_sessions);
  for (std::size_t k = 0; k < num_sessions; ++k) packed[k] = pack_parameters(states[k], params[k]);
  for (int j = 3; j < kNumFitParameters; ++j) {
    const auto u = static_cast<std::size_t>(j);
    if (!s.shared[u]) continue;
    std::vector<double> v;
    for (std::size_t k = 0; k < num_sessions; ++k) v.push_back(packed[k][j]);
    shared_value[u] = median_of(v);
    if (const auto it = options.shared_initial.find(fit_parameter_names()[u]); it != options.shared_initial.end())
      shared_value[u] = it->second;
  }
  {
    RotationalState dummy_state;
    ModelParameters held;
    Eigen::Matrix<double, kNumFitParameters, 1> x = Eigen::Matrix<double, kNumFitParameters, 1>::Zero();
    for (int j = 3; j < kNumFitParameters; ++j) x[j] = shared_value[static_cast<std::size_t>(j)];
    unpack_parameters(x, dummy_state, held);
    fo.fixed.apply(dummy_state, held);
    const auto y = pack_parameters(dummy_state, held);
    for (int j = 6; j < kNumFitParameters; ++j)
      if (s.shared[static_cast<std::size_t>(j)]) shared_value[static_cast<std::size_t>(j)] = y[j];
  }
  if (s.shared[kLambda] && s.shared[kMu]) {
    double& lambda = shared_value[kLambda];
    double& mu = shared_value[kMu];
    if (!inertia_ratios_physical(lambda, mu)) {
      if (s.shared_fixed[kLambda] && s.shared_fixed[kMu])
        throw InputError(InputLocation{"", 0, "lambda, mu"},
                         fmt::format("lambda = {}, mu = {} are not physical inertia ratios", lambda, mu));
      clamp_inertia_ratios(lambda, mu);
    }
  }

  // Every session's values with the shared ones in place; inertia start moved inside the domain.
  for (std::size_t k = 0; k < num_sessions; ++k) {
    SessionState& st = s.sessions[k];
    for (int j = 3; j < kNumFitParameters; ++j)
      if (s.shared[static_cast<std::size_t>(j)]) packed[k][j] = shared_value[static_cast<std::size_t>(j)];
    double lambda = packed[k][kLambda], mu = packed[k][kMu];
    if (!inertia_ratios_physical(lambda, mu)) {
      if (st.fixed[kLambda] && st.fixed[kMu])
        throw InputError(
            InputLocation{"", 0, "lambda, mu"},
            fmt::format("session '{}': lambda = {}, mu = {} are not physical inertia ratios", st.id, lambda, mu));
      clamp_inertia_ratios(lambda, mu);
      // Only a session's own ratio may move here (both shared were handled above).
      if (s.shared[kLambda]) lambda = packed[k][kLambda];
      if (s.shared[kMu]) mu = packed[k][kMu];
      if (!inertia_ratios_physical(lambda, mu))
        throw InputError(InputLocation{"", 0, "lambda, mu"},
                         fmt::format("session '{}': no physical start for its own inertia ratio with the shared one "
                                     "(lambda = {}, mu = {})",
                                     st.id, packed[k][kLambda], packed[k][kMu]));
      packed[k][kLambda] = lambda;
      packed[k][kMu] = mu;
    }
    st.q = states[k].q_body_to_teme;
    st.own = packed[k].tail<kNumScalarBlocks>();
  }
  for (int j = 3; j < kNumFitParameters; ++j)
    if (s.shared[static_cast<std::size_t>(j)]) s.shared_solver[slot(j)] = shared_value[static_cast<std::size_t>(j)];

  // Solver coordinates of the inertia ratios: (k3, μ) when both are free and on the same side.
  s.shared_k3 =
      fo.inertia_in_k1_k3 && s.shared[kLambda] && s.shared[kMu] && !s.shared_fixed[kLambda] && !s.shared_fixed[kMu];
  if (s.shared_k3) detail::inertia_to_k3(s.shared_solver[slot(kLambda)], s.shared_solver[slot(kMu)]);
  for (SessionState& st : s.sessions) {
    const bool own_k3 = !s.shared[kLambda] && !s.shared[kMu] && detail::solve_inertia_in_k3(fo, st.fixed);
    st.inertia_k3 = s.shared_k3 || own_k3;
    if (own_k3) detail::inertia_to_k3(st.own[slot(kLambda)], st.own[slot(kMu)]);
  }

  // Enough data for every unknown.
  int num_free_total = 0;
  for (int j = 0; j < kNumFitParameters; ++j)
    if (s.shared[static_cast<std::size_t>(j)] && !s.shared_fixed[static_cast<std::size_t>(j)]) ++num_free_total;
  for (const SessionState& st : s.sessions)
    for (int j = 0; j < kNumFitParameters; ++j)
      if (!s.shared[static_cast<std::size_t>(j)] && !st.fixed[static_cast<std::size_t>(j)]) ++num_free_total;
  num_free_total += static_cast<int>(s.calibration_entries.size());
  const int unknowns = num_free_total + num_linear_total;
  if (3 * s.n_total - unknowns <= 0)
    throw InputError(
        fmt::format("joint fit: {} measurements (3N = {}) are too few for {} free parameters and {} "
                    "linear terms",
                    s.n_total, 3 * s.n_total, num_free_total, num_linear_total));
  return s;
}

// Before each evaluation Ceres has written the trial point into the blocks: integrate every
// session's model with sensitivities there, in parallel (or through options.predictor, e.g. on
// MPI ranks), into its cost's cache. Each session writes only its own cache, and the costs then
// find the point cached (or, if the model failed, recompute and reject it), so nothing depends
// on the number of threads or ranks.
class ParallelSessionEvaluation final : public ceres::EvaluationCallback {
 public:
  ParallelSessionEvaluation(Setup& setup, int threads, std::shared_ptr<JointSessionPredictor> predictor)
      : setup_(setup), threads_(threads), predictor_(std::move(predictor)) {}
  void PrepareForEvaluation(bool /*evaluate_jacobians*/, bool new_evaluation_point) override {
    if (!new_evaluation_point) return;
    const std::size_t num_sessions = setup_.sessions.size();
    wanted_.assign(num_sessions, 0);
    keys_.resize(num_sessions);
    points_.resize(num_sessions);
    predictions_.resize(num_sessions);
    // The same arithmetic as ProjectedResidualCost::Evaluate, so that its cache key matches.
    for (std::size_t k = 0; k < num_sessions; ++k) {
      const SessionState& st = setup_.sessions[k];
      keys_[k] = values_from_solver(session_solver_scalars(setup_, st), st.inertia_k3);
      detail::to_state(st.q, keys_[k], st.torque_axis, points_[k].state, points_[k].params);
      wanted_[k] = inertia_ratios_physical(points_[k].params.lambda, points_[k].params.mu) && keys_[k].allFinite() &&
                   st.q.allFinite();
    }
    if (predictor_) {
      predictor_->predict(wanted_, points_, predictions_);
      for (std::size_t k = 0; k < num_sessions; ++k) store(k);
      return;
    }
    detail::parallel_for(static_cast<int>(num_sessions), threads_, [this](int kk) {
      const auto k = static_cast<std::size_t>(kk);
      if (!wanted_[k]) return;
      predict_joint_session(*setup_.sessions[k].model, points_[k], predictions_[k]);
      store(k);
    });
  }

 private:
  // Session k's prediction into its cache, when it is one.
  void store(std::size_t k) {
    JointSessionPrediction& p = predictions_[k];
    if (!wanted_[k] || !p.ok) return;
    SessionState& st = setup_.sessions[k];
    detail::CachedEvaluation entry;
    entry.q = st.q;
    entry.x = keys_[k];
    entry.h = std::move(p.h_model_nT);
    entry.jacobian = std::move(p.jacobian);
    std::lock_guard<std::mutex> lock(st.cache->mutex);
    st.cache->store(std::move(entry));
    p.ok = false;
  }

  Setup& setup_;
  int threads_;
  std::shared_ptr<JointSessionPredictor> predictor_;
  std::vector<char> wanted_;
  std::vector<Scalars> keys_;
  std::vector<JointSessionPoint> points_;
  std::vector<JointSessionPrediction> predictions_;
};

// Joint columns: free shared parameters first (ModelParameterIndex order), then the shared
// calibration's entries, then each session's free own parameters. column[k][j] is the column of
// parameter j of session k, or -1; calibration_column[e] that of entry e.
struct ColumnLayout {
  std::vector<std::array<int, kNumFitParameters>> column;
  std::vector<int> calibration_column;
  std::vector<std::string> names;
  std::vector<int> session, index;  // index −1 for a calibration entry
  int num_shared_free = 0;          // shared model parameters (without the calibration entries)
};

ColumnLayout make_layout(const Setup& s) {
  ColumnLayout out;
  std::array<int, kNumFitParameters> shared_column;
  shared_column.fill(-1);
  for (int j = 0; j < kNumFitParameters; ++j) {
    const auto u = static_cast<std::size_t>(j);
    if (s.shared[u] && !s.shared_fixed[u]) {
      shared_column[u] = static_cast<int>(out.names.size());
      out.names.push_back(fit_parameter_names()[u]);
      out.session.push_back(-1);
      out.index.push_back(j);
    }
  }
  out.num_shared_free = static_cast<int>(out.names.size());
  if (s.shared_calibration != Calibration::kNone) {
    for (const std::string& name : calibration_entry_names(s.shared_calibration)) {
      out.calibration_column.push_back(static_cast<int>(out.names.size()));
      out.names.push_back(name);
      out.session.push_back(-1);
      out.index.push_back(-1);
    }
  }
  for (std::size_t k = 0; k < s.sessions.size(); ++k) {
    std::array<int, kNumFitParameters> c = shared_column;
    for (int j = 0; j < kNumFitParameters; ++j) {
      const auto u = static_cast<std::size_t>(j);
      if (s.shared[u] || s.sessions[k].fixed[u]) continue;
      c[u] = static_cast<int>(out.names.size());
      out.names.push_back(s.sessions[k].id + "." + fit_parameter_names()[u]);
      out.session.push_back(static_cast<int>(k));
      out.index.push_back(j);
    }
    out.column.push_back(c);
  }
  return out;
}

// Step 1 of the statistics (fit_statistics.hpp) for every session at the current values, in
// parallel: values, residuals, linear terms and (with `jacobians`) the projected Jacobians.
void evaluate_sessions(Setup& s, std::vector<FitResult>& results, std::vector<detail::SolutionJacobian>* jacobians) {
  const auto num_sessions = static_cast<int>(s.sessions.size());
  results.assign(s.sessions.size(), FitResult{});
  if (jacobians != nullptr) jacobians->assign(s.sessions.size(), detail::SolutionJacobian{});
  detail::parallel_for(num_sessions, s.threads, [&](int k) {
    const auto u = static_cast<std::size_t>(k);
    SessionState& st = s.sessions[u];
    const Scalars x = values_from_solver(session_solver_scalars(s, st), st.inertia_k3);
    detail::evaluate_fit_values(*st.model, *st.h, st.weights, st.fixed, st.spec, st.torque_axis, st.q, x, *st.cache,
                                results[u], jacobians != nullptr ? &(*jacobians)[u] : nullptr, s.shared_calibration,
                                s.calibration_entries.data());
  });
}

}  // namespace joint_fit_internal

SharedParameters parse_shared_parameters(std::string_view text, std::string_view source) {
  using joint_fit_internal::shareable_names;
  std::set<int> out;
  bool calibration = false;
  const InputLocation where{"", 0, std::string(source)};
  for (std::size_t begin = 0; begin <= text.size();) {
    std::size_t end = text.find(',', begin);
    if (end == std::string_view::npos) end = text.size();
    const std::string name(trim(text.substr(begin, end - begin)));
    begin = end + 1;
    if (name.empty()) continue;
    if (name == "inertia") {
      out.insert({kLambda, kMu});
    } else if (name == "device") {
      out.insert({kGamma, kAlpha, kBeta});
    } else if (name == "p") {
      out.insert({kP1, kP2, kP3});
    } else if (std::find(shareable_names().begin(), shareable_names().end(), name) != shareable_names().end()) {
      out.insert(fit_parameter_index(name));
    } else if (name == "epsilon" || name == "epsilon_rate") {
      throw InputError(where, "'" + name +
                                  "' cannot be shared: a constant torque is each session's own (its axis from "
                                  "the fit options or the session's start)");
    } else if (name == "calibration") {
      calibration = true;
    } else if (name.rfind("theta", 0) == 0 || name.rfind("omega", 0) == 0 || name == "attitude" ||
               name == "quaternion") {
      throw InputError(where, fmt::format("'{}' cannot be shared: each session's initial state is its own", name));
    } else {
      throw InputError(where, fmt::format("unknown parameter '{}' (shareable: lambda, mu, gamma, alpha, beta, p1, "
                                          "p2, p3, inertia, device, p, calibration)",
                                          name));
    }
  }
  return SharedParameters{{out.begin(), out.end()}, calibration};
}

JointFitResult joint_fit(const std::vector<JointSession>& sessions, const JointFitOptions& options) {
  using namespace joint_fit_internal;
  const FitOptions& fo = options.fit;
  Setup s = build_setup(sessions, options);
  const auto num_sessions = s.sessions.size();

  // The problem: one residual block per session on [its q, 11 scalars: own or shared].
  ParallelSessionEvaluation callback(s, s.threads, options.predictor);
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.evaluation_callback = &callback;
  ceres::Problem problem(problem_options);
  for (SessionState& st : s.sessions) {
    detail::ScalarBlocks blocks;
    for (int j = 3; j < kNumFitParameters; ++j)
      blocks[slot(j)] =
          s.shared[static_cast<std::size_t>(j)] ? s.shared_solver.data() + slot(j) : st.own.data() + slot(j);
    detail::add_session_residual_block(
        problem,
        new detail::ProjectedResidualCost(*st.model, *st.h, st.weights, *st.cache, true, st.spec, st.inertia_k3,
                                          st.torque_axis, s.shared_calibration),
        st.q.data(), blocks, st.fixed, st.inertia_k3,
        s.shared_calibration != Calibration::kNone ? s.calibration_entries.data() : nullptr);
  }

  JointFitResult result;
  result.converged = true;
  result.termination = "evaluated at the initial values (max_iterations = 0)";
  const ColumnLayout layout = make_layout(s);
  const int m = static_cast<int>(layout.names.size());
  if (fo.max_iterations > 0 && m > 0) {
    ceres::Solver::Options solver_options = detail::local_fit_solver_options(
        fo, options.linear_solver == JointLinearSolver::kDenseQr ? ceres::DENSE_QR : ceres::SPARSE_NORMAL_CHOLESKY);
    // Eigen's sparse Cholesky (AMD ordering): deterministic, no BLAS threads; the normal matrix
    // is small (≤ 10 K + 8 columns) and its arrow structure keeps the factor sparse.
    solver_options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    if (summary.termination_type == ceres::FAILURE && summary.iterations.empty())
      throw NumericalError("joint fit: the model cannot be evaluated at the initial values (" + summary.message + ")");
    result.converged = summary.termination_type == ceres::CONVERGENCE;
    result.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    result.termination = summary.message;
  } else if (m == 0) {
    result.termination = "every parameter is fixed: evaluated at the given values";
  }

  // Values and projected Jacobians per session at the solution.
  std::vector<detail::SolutionJacobian> jacobians;
  evaluate_sessions(s, result.sessions, fo.compute_covariance ? &jacobians : nullptr);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double phi = 0.0;
  double linear_rank = 0.0;
  for (const FitResult& r : result.sessions) {
    phi += r.phi_nT2;
    linear_rank += 3.0 * r.weights.sum() - r.num_free - r.degrees_of_freedom;  // the session's linear rank
  }
  result.N_total = s.n_total;
  result.num_free = m;
  result.phi_nT2 = phi;
  result.degrees_of_freedom = 3.0 * s.n_total - m - linear_rank;
  const double sigma2 = result.degrees_of_freedom > 0.0 ? phi / result.degrees_of_freedom : nan;
  result.sigma_nT = std::sqrt(sigma2);

  // Shared values.
  for (int j = 0; j < kNumFitParameters; ++j) {
    const auto u = static_cast<std::size_t>(j);
    if (!s.shared[u]) continue;
    result.shared_indices.push_back(j);
    result.shared_names.push_back(fit_parameter_names()[u]);
    result.shared_free.push_back(!s.shared_fixed[u]);
  }
  const auto num_shared = static_cast<Eigen::Index>(result.shared_indices.size());
  result.shared_value.resize(num_shared);
  result.shared_sigma = Eigen::VectorXd::Constant(num_shared, nan);
  for (Eigen::Index a = 0; a < num_shared; ++a)
    result.shared_value[a] = result.sessions.front().value[static_cast<std::size_t>(result.shared_indices[a])];
  result.shared_calibration = s.shared_calibration;
  result.calibration_names = calibration_entry_names(s.shared_calibration);
  result.calibration_value = s.calibration_entries;
  result.calibration_sigma = Eigen::VectorXd::Constant(s.calibration_entries.size(), nan);
  for (std::size_t k = 0; k < num_sessions; ++k) result.session_ids.push_back(s.sessions[k].id);
  result.parameter_order = layout.names;
  result.parameter_session = layout.session;
  result.parameter_index = layout.index;

  // Per-session degrees of freedom: own parameters and linear terms, and a share of the shared.
  for (std::size_t k = 0; k < num_sessions; ++k) {
    FitResult& r = result.sessions[k];
    const double three_n = 3.0 * r.weights.sum();
    const double rank_k = three_n - r.num_free - r.degrees_of_freedom;
    const double own = r.num_free - layout.num_shared_free;
    const double shared_free = layout.num_shared_free + static_cast<double>(layout.calibration_column.size());
    r.degrees_of_freedom = three_n - own - rank_k - shared_free * three_n / (3.0 * s.n_total);
    r.sigma_nT = r.degrees_of_freedom > 0.0 ? std::sqrt(r.phi_nT2 / r.degrees_of_freedom) : nan;
    r.converged = result.converged;
    r.iterations = result.iterations;
    r.termination = result.termination;
  }

  if (fo.compute_covariance && m > 0) {
    // JᵀJ = Σ R_kᵀ R_k: each session's rows reduced by QR to a triangle over its columns (shared
    // free, then its own free), stacked; covariance.hpp's analysis of the stacked triangles is
    // that of the whole Jacobian (the same column norms and normal matrix) at a fraction of its size.
    // columns[k]: the session's columns of its projected Jacobian (a parameter's index, or
    // 15 + e for calibration entry e); joint[k]: their joint columns.
    std::vector<Eigen::MatrixXd> triangles(num_sessions);
    std::vector<std::vector<int>> columns(num_sessions), joint(num_sessions);
    for (std::size_t k = 0; k < num_sessions; ++k) {
      for (int c = 0; c < m; ++c) {
        const auto u = static_cast<std::size_t>(c);
        if (layout.session[u] != -1 && layout.session[u] != static_cast<int>(k)) continue;
        // The calibration entries' columns follow the shared parameters'.
        const int index = layout.index[u];
        columns[k].push_back(index >= 0 ? index : kNumFitParameters + c - layout.num_shared_free);
        joint[k].push_back(c);
      }
    }
    detail::parallel_for(static_cast<int>(num_sessions), s.threads, [&](int kk) {
      const auto k = static_cast<std::size_t>(kk);
      const Eigen::MatrixXd& jp = jacobians[k].projected;
      Eigen::MatrixXd block(jp.rows(), static_cast<Eigen::Index>(columns[k].size()));
      for (std::size_t c = 0; c < columns[k].size(); ++c)
        block.col(static_cast<Eigen::Index>(c)) = jp.col(columns[k][c]);
      const Eigen::Index rows = std::min(block.rows(), block.cols());
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(block);
      triangles[k] = qr.matrixQR().topRows(rows).triangularView<Eigen::Upper>();
    });
    Eigen::Index total_rows = 0;
    for (const auto& t : triangles) total_rows += t.rows();
    Eigen::MatrixXd stacked = Eigen::MatrixXd::Zero(total_rows, m);
    Eigen::Index row = 0;
    for (std::size_t k = 0; k < num_sessions; ++k) {
      for (std::size_t c = 0; c < columns[k].size(); ++c)
        stacked.block(row, joint[k][c], triangles[k].rows(), 1) = triangles[k].col(static_cast<Eigen::Index>(c));
      row += triangles[k].rows();
    }
    const CovarianceAnalysis cov = analyse_covariance(stacked, sigma2, fo.rank_tolerance);
    result.covariance = cov.covariance;
    result.correlation = cov.correlation;
    result.singular_values = cov.singular_values;
    result.condition_number = cov.condition_number;
    for (Eigen::Index a = 0; a < num_shared; ++a) {
      const int c = layout.column.front()[static_cast<std::size_t>(result.shared_indices[static_cast<std::size_t>(a)])];
      if (c >= 0) result.shared_sigma[a] = cov.sigma[c];
    }

    // Each session's marginal block over its free parameters (fit()'s free_indices order).
    const std::vector<bool> undetermined = [&] {
      std::vector<bool> u(static_cast<std::size_t>(m), false);
      for (int c : cov.undetermined) u[static_cast<std::size_t>(c)] = true;
      return u;
    }();
    Eigen::VectorXd shared_sigma(static_cast<Eigen::Index>(layout.calibration_column.size()));
    for (std::size_t e = 0; e < layout.calibration_column.size(); ++e)
      shared_sigma[static_cast<Eigen::Index>(e)] = cov.sigma[layout.calibration_column[e]];
    // (Its free parameters, then the shared calibration's entries: they enter its linear terms'
    // covariance.)
    for (std::size_t k = 0; k < num_sessions; ++k) {
      FitResult& r = result.sessions[k];
      std::vector<int> cols;
      for (int j : r.free_indices) cols.push_back(layout.column[k][static_cast<std::size_t>(j)]);
      cols.insert(cols.end(), layout.calibration_column.begin(), layout.calibration_column.end());
      const auto mk = static_cast<Eigen::Index>(cols.size());
      CovarianceAnalysis sub;
      sub.covariance.resize(mk, mk);
      sub.correlation.resize(mk, mk);
      sub.sigma.resize(mk);
      for (Eigen::Index a = 0; a < mk; ++a) {
        const int ca = cols[static_cast<std::size_t>(a)];
        sub.sigma[a] = cov.sigma[ca];
        if (undetermined[static_cast<std::size_t>(ca)] && a < static_cast<Eigen::Index>(r.free_indices.size()))
          sub.undetermined.push_back(static_cast<int>(a));
        for (Eigen::Index b = 0; b < mk; ++b) {
          const int cb = cols[static_cast<std::size_t>(b)];
          sub.covariance(a, b) = cov.covariance(ca, cb);
          sub.correlation(a, b) = cov.correlation(ca, cb);
        }
      }
      // The spectrum and conditioning belong to the joint problem (in JointFitResult).
      sub.condition_number = nan;
      sub.rank = cov.rank;
      detail::fill_fit_statistics(sub, sigma2, jacobians[k], s.sessions[k].spec, fo.correlation_warning, r);
      if (s.shared_calibration != Calibration::kNone)
        r.calibration.matrix_sigma = calibration_sigma_matrix(s.shared_calibration, shared_sigma);
    }
    result.calibration_sigma = shared_sigma;

    // Joint-level warnings: the shared parameters, and pairs across sessions.
    for (int c : cov.undetermined) {
      if (layout.session[static_cast<std::size_t>(c)] < 0)
        result.warnings.push_back(fmt::format("shared parameter '{}' is not determined by the data (rank {} of {})",
                                              layout.names[static_cast<std::size_t>(c)], cov.rank, m));
    }
    for (int a = 0; a < m; ++a) {
      for (int b = a + 1; b < m; ++b) {
        const int sa = layout.session[static_cast<std::size_t>(a)], sb = layout.session[static_cast<std::size_t>(b)];
        const bool across = (sa < 0 && sb < 0) || (sa >= 0 && sb >= 0 && sa != sb);
        const double rho = cov.correlation(a, b);
        if (across && std::isfinite(rho) && std::abs(rho) > fo.correlation_warning)
          result.warnings.push_back(fmt::format("strong correlation {:.4f} between '{}' and '{}'", rho,
                                                layout.names[static_cast<std::size_t>(a)],
                                                layout.names[static_cast<std::size_t>(b)]));
      }
    }
    if (std::isfinite(cov.condition_number) && cov.condition_number > 1e8 && cov.undetermined.empty())
      result.warnings.push_back(
          fmt::format("ill-conditioned joint problem: condition number {:.3g}", cov.condition_number));
  }
  for (FitResult& r : result.sessions) {
    if (!r.converged) {
      r.warnings.insert(r.warnings.begin(), fmt::format("joint fit did not converge: {}", r.termination));
    }
  }
  if (!result.converged)
    result.warnings.insert(result.warnings.begin(), fmt::format("joint fit did not converge: {}", result.termination));
  return result;
}

JointEvaluation evaluate_joint_problem(const std::vector<JointSession>& sessions, const JointFitOptions& options) {
  using namespace joint_fit_internal;
  Setup s = build_setup(sessions, options);
  const ColumnLayout layout = make_layout(s);
  std::vector<FitResult> results;
  std::vector<detail::SolutionJacobian> jacobians;
  evaluate_sessions(s, results, &jacobians);
  JointEvaluation out;
  out.parameter_order = layout.names;
  Eigen::Index rows = 0;
  for (const FitResult& r : results) rows += 3 * r.N;
  out.residual_nT = Eigen::VectorXd::Zero(rows);
  out.jacobian = Eigen::MatrixXd::Zero(rows, static_cast<Eigen::Index>(layout.names.size()));
  Eigen::Index row = 0;
  for (std::size_t k = 0; k < results.size(); ++k) {
    const Eigen::Index n3 = 3 * results[k].N;
    out.residual_nT.segment(row, n3) = Eigen::Map<const Eigen::VectorXd>(results[k].residual_nT.data(), n3);
    for (int j = 0; j < kNumFitParameters; ++j) {
      const int c = layout.column[k][static_cast<std::size_t>(j)];
      // The residual is measured − model: its Jacobian is minus the model's projected one.
      if (c >= 0) out.jacobian.block(row, c, n3, 1) -= jacobians[k].projected.col(j);
    }
    for (std::size_t e = 0; e < layout.calibration_column.size(); ++e)
      out.jacobian.block(row, layout.calibration_column[e], n3, 1) -=
          jacobians[k].projected.col(kNumFitParameters + static_cast<Eigen::Index>(e));
    row += n3;
  }
  return out;
}

}  // namespace magrec
