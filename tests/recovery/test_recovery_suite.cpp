// Recovery of known truth from simulated sessions with NO prior (issue 5): 17 sessions made by
// the simulator (the same code as `magrec simulate`) spanning inclinations 51.6°, 64.9° and
// 97.5°, rates 0.01–100 deg/s (one torqued up from 0.013 deg/s), sampling 0.2–30 s, spans
// 10 min–12 h, noise 10–1000 nT, with and without gaps, and hard-iron-like biases. For each: the
// global search followed by the fit must reach Φ within 0.1 % of the fit started at the truth,
// and every estimated parameter must lie within 4 σ of the truth.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/angles.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/global_search.hpp"
#include "magrec/estimate/reconstruct.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/session_case.hpp"
#include "magrec/simulate/simulate_session.hpp"
#include "random_axis_and_attitude.hpp"

using namespace magrec;

namespace {

using magrec::test::kDeg;

const char* const kIss =
    "1 90001U 24001A   24100.50000000  .00001000  00000-0  20000-4 0  9996\n"
    "2 90001  51.6400 200.0000 0005000  80.0000 280.0000 15.50000000    15\n";
const char* const kAist =
    "1 39133U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9992\n"
    "2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109\n";
const char* const kSso =
    "1 90002U 24002A   24100.50000000  .00000200  00000-0  10000-4 0  9998\n"
    "2 90002  97.5000  45.0000 0012000 120.0000 240.0000 14.60000000    17\n";

struct RecoveryCase {
  const char* name;
  const char* tle;
  const char* t1;
  double rate_deg_s, step_s, span_min, sigma_nT;
  int gaps;
  double lambda, mu;
  // Non-null: the global search is known to miss the global minimum here (reported in the issue
  // and docs/estimation.md); the case is run through reconstruct() and must be found or flagged.
  const char* known_failure = nullptr;
  // Non-null: the whole case as CASE.toml text (a session of scripts/sweep-recovery.py, with its
  // own truth, misalignment, p, bias and seed); the fields above then only describe it.
  const char* case_toml = nullptr;
};

// Sweep session s001 (scripts/sweep-recovery.py --seed 1): 0.013 deg/s whose rate the magnetic
// torque raises ×5 within 26 min, misalignment up to 0.15 rad. The signal-fraction horizon applied
// to fits with p still held at 0 lost it (σ 2268 nT instead of 24).
const char* const kSlowTorqued = R"([satellite]
tle = """1 90002U 24002A   24100.50000000  .00000200  00000-0  10000-4 0  9998
2 90002  97.5000  45.0000 0012000 120.0000 240.0000 14.60000000    17
"""
[session]
t1 = "2024-04-09T23:34:00Z"
span_min = 25.808046702955128
steps_s = [1.646334070216096]
gaps = 0
seed = 758791
[truth]
lambda = 1.1941371379345909
mu = -0.4804479895363693
gamma = 0.14397861151811597
alpha = -0.15164401607767744
beta = -0.06692192585594836
p1 = 3.543750521332294e-05
p2 = 3.379068315124475e-05
p3 = 6.983049388791354e-05
omega_rad_s = [-0.00019045803592618316, 1.5043907309842078e-05, 0.00012453401407046627]
quaternion = [-0.3852884478515487, 0.09994914544465244, 0.9090176571999073, 0.123490401148511]
[noise]
sigma_nT = 23.540329191514815
bias_nT = [-15578.60000771696, 66007.13865486541, 34061.113282814214]
)";

// `make sweep --seed 1` session s000: a slow creep of the residual variance (×1.1-1.2 per step)
// that a step-to-step track-loss ratio missed.
const char* const kCreep = R"([satellite]
tle = """1 90001U 24001A   24100.50000000  .00001000  00000-0  20000-4 0  9996
2 90001  51.6400 200.0000 0005000  80.0000 280.0000 15.50000000    15
"""
[session]
t1 = "2024-04-09T14:13:00Z"
span_min = 309.08146983250043
steps_s = [1.5454073491625022]
gaps = 1
seed = 239875
[truth]
lambda = 0.6650861851394855
mu = 0.4697324008426361
gamma = 0.036461374000521574
alpha = -0.1591091367559807
beta = -0.07302814712944633
p1 = -7.642846223658819e-05
p2 = 2.392738168407973e-05
p3 = -7.852720983129842e-05
omega_rad_s = [-0.031186399472390165, 0.005494352490681664, 0.009333716986941128]
quaternion = [0.558834733675459, 0.38849294978666105, -0.307980468919044, -0.6647743971967807]
[noise]
sigma_nT = 277.38314292695895
bias_nT = [76246.7717844311, 37296.77083581596, 93808.1300588199]
)";

std::ostream& operator<<(std::ostream& os, const RecoveryCase& c) { return os << c.name; }

// iss_0p01dps_12h_30s with the rate axis and attitude its seed gives when the draws are taken
// first component first (what a clang build drew before make_case sequenced them): the same
// 0.01 deg/s over 12 h at 30 s, 10 nT. The kinematic stage ranks 0.126 deg/s first; the leader
// loses the track from the 1825 s window on and none of the three re-seeds returns to the noise:
// Φ 6.2·10⁶ times the truth fit's (σ 25 000 nT for 10).
const char* const kSlowOtherAxis = R"([satellite]
tle = """1 90001U 24001A   24100.50000000  .00001000  00000-0  20000-4 0  9996
2 90001  51.6400 200.0000 0005000  80.0000 280.0000 15.50000000    15
"""
[session]
t1 = "2024-04-09T02:00:00Z"
span_min = 720.0
steps_s = [30.0]
gaps = 0
seed = 1012
[truth]
lambda = 1.3
mu = 0.5
gamma = 0.03
alpha = -0.05
beta = 0.08
p1 = 4e-5
p2 = -3e-5
p3 = 5e-5
omega_rad_s = [-4.8083513188132825e-05, -0.00014092983500369033, -9.1041195862038934e-05]
quaternion = [0.43666654442395542, 0.76642616411836739, -0.38725787454193511, 0.26822491036611423]
[noise]
sigma_nT = 10.0
bias_nT = [2.0e4, -1.5e4, 8.0e3]
)";

const RecoveryCase kCases[] = {
    {"iss_slow_0p1dps", kIss, "2024-04-09T14:00:00Z", 0.1, 10.0, 120.0, 100.0, 0, 1.226, 0.306},
    {"iss_5dps_gaps", kIss, "2024-04-09T15:00:00Z", 5.0, 5.0, 180.0, 500.0, 2, 0.8, 0.5},
    {"iss_30dps_1s", kIss, "2024-04-09T16:00:00Z", 30.0, 1.0, 30.0, 50.0, 0, 1.5, -0.2},
    {"iss_60dps_1000nT", kIss, "2024-04-09T17:00:00Z", 60.0, 1.0, 30.0, 1000.0, 0, 1.05, 0.1},
    {"aist_1dps_6h_gaps", kAist, "2013-05-16T13:00:00Z", 1.0, 10.0, 360.0, 817.0, 3, 1.226, 0.306},
    {"aist_seedlike", kAist, "2013-05-16T20:25:29Z", 3.7, 5.0, 214.4, 817.0, 0, 1.226, 0.306},
    {"aist_15dps_10nT", kAist, "2013-05-16T14:00:00Z", 15.0, 2.0, 60.0, 10.0, 0, 0.9, 0.7},
    {"aist_0p5dps_4h", kAist, "2013-05-16T15:00:00Z", 0.5, 10.0, 240.0, 200.0, 1, 1.3, 0.15},
    {"sso_2dps_90min", kSso, "2024-04-09T14:00:00Z", 2.0, 5.0, 90.0, 300.0, 0, 1.1, 0.4},
    {"sso_10dps_gap", kSso, "2024-04-09T18:00:00Z", 10.0, 2.0, 45.0, 100.0, 1, 0.7, 0.9},
    {"sso_0p2dps_6h", kSso, "2024-04-09T20:00:00Z", 0.2, 10.0, 360.0, 50.0, 0, 1.4, 0.2},
    {"sso_45dps_1s", kSso, "2024-04-10T02:00:00Z", 45.0, 1.0, 30.0, 400.0, 0, 1.2, -0.5},
    // The edges of the design range (docs/design.md §3): very slow over 12 h at 30 s, very fast at
    // 0.2 s, and a strongly nutating fast rotator at low noise.
    {"iss_0p01dps_12h_30s", kIss, "2024-04-09T02:00:00Z", 0.01, 30.0, 720.0, 10.0, 0, 1.3, 0.5},
    {"sso_100dps_0p2s_10min", kSso, "2024-04-10T04:00:00Z", 100.0, 0.2, 10.0, 10.0, 0, 0.6, -0.3},
    {"aist_15dps_nutating", kAist, "2013-05-16T16:00:00Z", 15.0, 2.0, 60.0, 10.0, 0, 0.64, -0.38},
    {"sso_0p013dps_torqued", kSso, "2024-04-09T23:34:00Z", 0.0131, 1.646, 25.8, 23.5, 0, 1.194, -0.480, nullptr,
     kSlowTorqued},
    {"iss_1p9dps_5h_creep", kIss, "2024-04-09T14:13:00Z", 1.89, 1.545, 309.1, 277.4, 1, 0.665, 0.470, nullptr, kCreep},
    {"iss_0p01dps_12h_other_axis", kIss, "2024-04-09T02:00:00Z", 0.01, 30.0, 720.0, 10.0, 0, 1.3, 0.5,
     "the search ranks a 0.126 deg/s start first and loses the track (docs/estimation.md, Known limits)",
     kSlowOtherAxis},
};

SessionCase make_case(const RecoveryCase& rc, unsigned long long seed) {
  if (rc.case_toml != nullptr) return parse_session_case(rc.case_toml, rc.name);
  SessionCase c;
  c.tle_text = rc.tle;
  c.tle_source = rc.name;
  c.t1 = UtcInstant::parse(rc.t1);
  c.span_s = rc.span_min * 60.0;
  c.steps_s = {rc.step_s};
  c.gaps = rc.gaps;
  c.seed = seed;
  std::mt19937_64 rng(seed);
  const magrec::test::AxisAndAttitude draw = magrec::test::random_axis_and_attitude(rng);
  c.initial.omega_body_rad_s = draw.unit_axis * rc.rate_deg_s * kDeg;
  c.initial.q_body_to_teme = draw.q_body_to_teme;
  c.truth.lambda = rc.lambda;
  c.truth.mu = rc.mu;
  c.truth.gamma_rad = 0.03;
  c.truth.alpha_rad = -0.05;
  c.truth.beta_rad = 0.08;
  c.truth.p_seed = Eigen::Vector3d(4e-5, -3e-5, 5e-5);
  c.sigma_nT = rc.sigma_nT;
  c.bias_nT = Eigen::Vector3d(2.0e4, -1.5e4, 8.0e3);
  return c;
}

class Recovery : public ::testing::TestWithParam<RecoveryCase> {};

TEST_P(Recovery, GlobalSearchFindsTheMinimumAndTruthIsWithinFourSigma) {
  const RecoveryCase& rc = GetParam();
  // MAGREC_RUN_KNOWN_FAILURES=1 runs the known failures too (when working on the search).
  const char* run_all = std::getenv("MAGREC_RUN_KNOWN_FAILURES");
  const bool known_failure = rc.known_failure != nullptr && (run_all == nullptr || std::string(run_all) != "1");
  // The seed is the case's position in kCases (GetParam() is a copy, so find it by name).
  unsigned long long index = 0;
  while (std::string(kCases[index].name) != rc.name) ++index;
  const SessionCase c = make_case(rc, 1000 + index);
  const Tle tle = parse_tle_text(c.tle_text, c.tle_source).front();
  const std::vector<double> times = session_sample_times(c);
  auto env = std::make_shared<SessionEnvironment>(Sgp4(tle), IgrfModel::igrf14(), c.t1, times.back());
  const MeasurementModel model(env, times);
  const SimulatedSession s = simulate_session(c, model);

  FitOptions options;
  InitialGuess truth{c.initial, c.truth};
  const FitResult from_truth = fit(model, s.h_device_nT, truth, options);
  ASSERT_TRUE(from_truth.converged) << from_truth.termination;

  if (known_failure) {
    // The plain search misses it; the pipeline must then not call its answer a success: found,
    // or flagged suspect (issue 13). One round here: three (measured: 36 s of CPU in Release, too
    // much for the sanitized suite) do not find it either (σ 22 810 nT, flagged).
    ReconstructOptions ro;
    ro.fit = options;
    ro.search.threads = 1;
    ro.max_search_rounds = 1;
    const Reconstruction rec = reconstruct(env, times, s.h_device_nT, {}, std::nullopt, ro);
    const bool found = rec.fit.phi_nT2 <= from_truth.phi_nT2 * 1.001;
    std::printf("%s (%s): %zu rounds, sigma %.2f nT (truth start %.2f), verdict %s: %s\n", rc.name, rc.known_failure,
                rec.rounds.size(), rec.fit.sigma_nT, from_truth.sigma_nT, rec.diagnostics.suspect ? "suspect" : "good",
                rec.diagnostics.reason.c_str());
    EXPECT_TRUE(found || rec.diagnostics.suspect) << "a silent miss: a wrong answer with a good verdict";
    return;
  }
  GlobalSearchOptions search;
  search.fixed = options.fixed;
  search.threads = 1;  // ctest runs the cases side by side
  const auto start = std::chrono::steady_clock::now();
  const GlobalSearchResult found = global_search(*env, times, s.h_device_nT, measurement_model_factory(env), search);
  const double search_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%s: global search %.1f s\n", rc.name, search_s);
  for (const std::string& line : found.log) std::printf("  %s\n", line.c_str());
  const FitResult blind = fit(model, s.h_device_nT, found.guess, options);
  std::printf("%s: N = %zu, sigma %.2f nT (truth start %.2f), Phi ratio - 1 = %.2e\n", rc.name, times.size(),
              blind.sigma_nT, from_truth.sigma_nT, blind.phi_nT2 / from_truth.phi_nT2 - 1.0);
  EXPECT_TRUE(blind.converged) << blind.termination;
  EXPECT_LE(blind.phi_nT2, from_truth.phi_nT2 * 1.001);

  const double truth_values[8] = {c.truth.lambda,   c.truth.mu,        c.truth.gamma_rad, c.truth.alpha_rad,
                                  c.truth.beta_rad, c.truth.p_seed[0], c.truth.p_seed[1], c.truth.p_seed[2]};
  const int indices[8] = {kLambda, kMu, kGamma, kAlpha, kBeta, kP1, kP2, kP3};
  double worst_z = 0.0;
  for (int k = 0; k < 8; ++k) {
    const auto i = static_cast<std::size_t>(indices[k]);
    const double z = (blind.value[i] - truth_values[k]) / blind.sigma[i];
    worst_z = std::max(worst_z, std::abs(z));
    EXPECT_LE(std::abs(z), 4.0) << fit_parameter_names()[i] << " = " << blind.value[i] << " ± " << blind.sigma[i]
                                << ", truth " << truth_values[k];
  }
  for (int k = 0; k < 3; ++k) {
    const double z = (blind.initial_state.omega_body_rad_s[k] - c.initial.omega_body_rad_s[k]) /
                     blind.sigma[static_cast<std::size_t>(kOmega1 + k)];
    worst_z = std::max(worst_z, std::abs(z));
    EXPECT_LE(std::abs(z), 4.0) << "omega" << k + 1;
  }
  std::printf("%s: max |z| = %.2f\n", rc.name, worst_z);
}

INSTANTIATE_TEST_SUITE_P(Sessions, Recovery, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<RecoveryCase>& param_info) {
                           return std::string(param_info.param.name);
                         });

}  // namespace
