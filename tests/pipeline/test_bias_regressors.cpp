// The bias regressors of a session (pipeline/bias_regressors.hpp) on the real SUCHAI-3 window of
// examples/suchai3-2023-09-04: the shadow indicator against the satellite's own sun sensors (all
// three currents are 0 exactly when it is dark), the first-order response against its analytic
// form after a step, file columns read and windowed with the samples, and the refusals (a column
// not in the file, a session without an eclipse, bad option text).
// Units: s since t1, mA (sun-sensor currents), indicator dimensionless.
#include <gtest/gtest.h>

#include <cmath>

#include "magrec/core/error.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/pipeline/bias_regressors.hpp"

namespace magrec {
namespace {

const std::string kRealDir = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/suchai3-2023-09-04";
const std::string kRealCsv = kRealDir + "/suchai3_20230904_mag_gyro_1hz.csv";
const std::string kRealTle = kRealDir + "/suchai3_tle_2023-08-29_2023-09-10.txt";

FitConfig suchai_config(const char* from, const char* to) {
  FitConfig c;
  c.input.columns = parse_column_map("time=utc,h1=mag_x,h2=mag_y,h3=mag_z");
  c.input.unit = "mG";
  c.from = UtcInstant::parse(from);
  c.to = UtcInstant::parse(to);
  c.bias.columns = {"sun2", "sun3", "sun4"};
  return c;
}

// 14:55-15:25 crosses the eclipse entry (sensors fade 15:07:17-15:07:28, docs/validation.md).
TEST(SessionBiasRegressors, ShadowIndicatorAgreesWithTheSunSensors) {
  FitConfig config = suchai_config("2023-09-04T14:55:00Z", "2023-09-04T15:25:00Z");
  config.bias.eclipse = true;
  const Session s = Session::from_files(kRealCsv, kRealTle, config);
  const std::vector<BiasRegressor> r = session_bias_regressors(s, config.bias, 0.0, false);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[0].name, "sun2");
  EXPECT_EQ(r[3].name, "eclipse");
  ASSERT_EQ(r[3].values.size(), s.measurements().size());
  // The columns are the window's samples, in order.
  EXPECT_EQ(r[1].values, s.measurements().extra.at("sun3"));
  int lit_agree = 0, dark_agree = 0, lit = 0, dark = 0;
  for (std::size_t k = 0; k < r[3].values.size(); ++k) {
    const double current = r[0].values[k] + r[1].values[k] + r[2].values[k];
    const double shadow = r[3].values[k];
    if (shadow > 0.999) {
      ++dark;
      dark_agree += current == 0.0;
      if (current != 0.0) {
        EXPECT_LT(std::abs(s.measurements().time[k].seconds_since(UtcInstant::parse("2023-09-04T15:07:26Z"))), 5.0);
      }
    } else if (shadow < 0.001) {
      ++lit;
      lit_agree += current > 0.0;
    }
  }
  EXPECT_GT(dark, 1000);
  EXPECT_GT(lit, 600);
  // In the umbra every sensor reads 0, but for 3 s (15:07:25-15:07:27, 65 → 5 mA): the sensors fade
  // until 15:07:28, the model's spherical, airless Earth is fully dark from 15:07:25.
  EXPECT_GE(dark_agree, dark - 3);
  EXPECT_GE(lit_agree, lit - 5) << "a lit sample with all three sensors at 0 (faces turned away) is rare at 56 deg/s";
}

// After the entry the response with τ is 1 − exp(−(t − t_e)/τ) (the 10-s penumbra ≪ τ), from 0.
TEST(SessionBiasRegressors, ResponseFollowsTheAnalyticStepResponse) {
  FitConfig config = suchai_config("2023-09-04T14:55:00Z", "2023-09-04T15:35:00Z");
  config.bias.columns.clear();
  const Session s = Session::from_files(kRealCsv, kRealTle, config);
  // τ = 120 s: its history (6τ, from 14:43) lies in sunlight, 35 min after the previous exit.
  const double tau = 120.0;
  const std::vector<double> response = shadow_response(s, tau, 0.0);
  const std::vector<double> indicator = shadow_indicator(s, s.t_s(), 0.0);
  ASSERT_EQ(response.size(), s.t_s().size());
  // t_e: the indicator's half level, by linear interpolation between samples.
  double t_half = -1.0;
  for (std::size_t k = 1; k < indicator.size() && t_half < 0; ++k)
    if (indicator[k - 1] < 0.5 && indicator[k] >= 0.5)
      t_half =
          s.t_s()[k - 1] + (0.5 - indicator[k - 1]) / (indicator[k] - indicator[k - 1]) * (s.t_s()[k] - s.t_s()[k - 1]);
  ASSERT_GT(t_half, 0.0);
  EXPECT_NEAR(s.t1().plus_seconds(t_half).seconds_since(UtcInstant::parse("2023-09-04T15:07:20.2Z")), 0.0, 1.0);
  for (std::size_t k = 0; k < response.size(); ++k) {
    const double t = s.t_s()[k];
    if (t < t_half - 30.0) {
      EXPECT_NEAR(response[k], 0.0, 1e-12) << t;
    } else if (t > t_half + 60.0) {
      EXPECT_NEAR(response[k], 1.0 - std::exp(-(t - t_half) / tau), 2e-3) << t;
    }
  }
}

// A window that starts 5 min after the eclipse exit (15:42:59) carries the relaxation from it:
// its response agrees on every sample with that of the whole 90 min, computed from 14:48 (found:
// within 1.1e-3 for τ = 1800 s, whose 3-h history starts in an earlier orbit's cycle).
TEST(SessionBiasRegressors, ResponseCarriesTheHistoryBeforeTheWindow) {
  FitConfig late_config = suchai_config("2023-09-04T15:48:00Z", "2023-09-04T16:18:00Z");
  FitConfig whole_config = suchai_config("2023-09-04T14:48:00Z", "2023-09-04T16:18:00Z");
  late_config.bias.columns.clear();
  whole_config.bias.columns.clear();
  const Session late = Session::from_files(kRealCsv, kRealTle, late_config);
  const Session whole = Session::from_files(kRealCsv, kRealTle, whole_config);
  for (double tau : {300.0, 1800.0}) {
    const std::vector<double> r_late = shadow_response(late, tau, 0.0);
    const std::vector<double> r_whole = shadow_response(whole, tau, 0.0);
    const double offset_s = late.t1().seconds_since(whole.t1());
    std::size_t j = 0, compared = 0;
    for (std::size_t k = 0; k < r_late.size(); ++k) {
      const double t = late.t_s()[k] + offset_s;
      while (j < whole.t_s().size() && whole.t_s()[j] < t - 1e-6) ++j;
      if (j == whole.t_s().size() || std::abs(whole.t_s()[j] - t) > 1e-6) continue;
      // Each history starts from equilibrium 6τ back, |r − s| ≤ 1 there: each is off by ≤ e^−6.
      EXPECT_NEAR(r_late[k], r_whole[j], std::exp(-kResponseHistoryTaus)) << "tau " << tau << " t " << t;
      ++compared;
    }
    EXPECT_EQ(compared, r_late.size());
    // The 36-min eclipse left the response well above 0 at 15:48 (it would be 0 from equilibrium
    // at t1), decaying through the window: after the exit at t_x ≈ 15:43, r = r_x e^(−(t − t_x)/τ).
    EXPECT_GT(r_late.front(), tau == 300.0 ? 0.2 : 0.5) << tau;
    const double t_span = late.t_s().back() - late.t_s().front();
    EXPECT_NEAR(r_late.back() / r_late.front(), std::exp(-t_span / tau), 1e-3 * std::exp(-t_span / tau) + 1e-9) << tau;
  }
}

// With the bias drift, a relaxation that is a straight line over the window is left out with a
// warning: 15:48-16:18 starts 5 min after the exit, so the τ = 1800 s response decays over one τ
// (R² 0.984 against a line); τ = 300 s decays over six and stays. Without the drift both stay,
// and across the entry (14:50-15:20) the response is far from a line and stays with the drift.
TEST(SessionBiasRegressors, AStraightLineRelaxationIsLeftOutBesideTheDrift) {
  FitConfig late = suchai_config("2023-09-04T15:48:00Z", "2023-09-04T16:18:00Z");
  late.bias.columns.clear();
  late.bias.eclipse_relax_s = {300.0, 1800.0};
  const Session s = Session::from_files(kRealCsv, kRealTle, late);
  std::vector<std::string> warnings;
  const std::vector<BiasRegressor> with_drift = session_bias_regressors(s, late.bias, 0.0, true, &warnings);
  ASSERT_EQ(with_drift.size(), 1u);  // the step is 0 all through (left out as constant), τ = 300 s stays
  EXPECT_EQ(with_drift[0].name, "eclipse_tau300s");
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[1].find("'eclipse_tau1800s' is a straight line in time over the session to R^2 = 0.98"),
            std::string::npos)
      << warnings[1];
  warnings.clear();
  EXPECT_EQ(session_bias_regressors(s, late.bias, 0.0, false, &warnings).size(), 2u);
  EXPECT_EQ(warnings.size(), 1u);
  FitConfig entry = suchai_config("2023-09-04T14:50:00Z", "2023-09-04T15:20:00Z");
  entry.bias.columns.clear();
  entry.bias.eclipse_relax_s = {1800.0};
  const Session e = Session::from_files(kRealCsv, kRealTle, entry);
  EXPECT_EQ(session_bias_regressors(e, entry.bias, 0.0, true).size(), 2u);
}

TEST(SessionBiasRegressors, Refusals) {
  // All sunlit: no eclipse step to fit; the currents vary. Left out with a warning.
  FitConfig config = suchai_config("2023-09-04T14:50:00Z", "2023-09-04T15:00:00Z");
  config.bias.eclipse = true;
  const Session s = Session::from_files(kRealCsv, kRealTle, config);
  std::vector<std::string> warnings;
  const std::vector<BiasRegressor> sunlit = session_bias_regressors(s, config.bias, 0.0, false, &warnings);
  ASSERT_EQ(sunlit.size(), 3u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("'eclipse' is constant (0)"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("does not cross the Earth's shadow"), std::string::npos) << warnings[0];
  // All in the umbra: the currents are 0 throughout, the indicator 1; all three columns left out.
  FitConfig dark = suchai_config("2023-09-04T15:10:00Z", "2023-09-04T15:30:00Z");
  const Session d = Session::from_files(kRealCsv, kRealTle, dark);
  warnings.clear();
  EXPECT_TRUE(session_bias_regressors(d, dark.bias, 0.0, false, &warnings).empty());
  EXPECT_EQ(warnings.size(), 3u);
  // A column not read.
  BiasRegressorConfig other;
  other.columns = {"sun9"};
  try {
    session_bias_regressors(s, other, 0.0, false);
    ADD_FAILURE() << "no refusal";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'sun9'"), std::string::npos) << e.what();
  }
  // A column the file lacks is refused when reading.
  FitConfig missing = suchai_config("2023-09-04T14:50:00Z", "2023-09-04T15:00:00Z");
  missing.bias.columns = {"sun7"};
  EXPECT_THROW(Session::from_files(kRealCsv, kRealTle, missing), InputError);
  // Option text.
  EXPECT_THROW(parse_bias_regressor_columns("sun2,,sun3", "--bias-regressors"), InputError);
  EXPECT_THROW(parse_bias_regressor_columns("sun2,sun2", "--bias-regressors"), InputError);
  EXPECT_EQ(parse_bias_regressor_columns(" sun2 , sun3 ", "x"), (std::vector<std::string>{"sun2", "sun3"}));
  EXPECT_TRUE(parse_bias_regressor_columns(" none ", "--bias-regressors").empty());  // clears FIT.toml's list
  EXPECT_THROW(parse_bias_regressor_columns("", "--bias-regressors"), InputError);
  EXPECT_THROW(parse_relaxation_times("600,abc", "--bias-eclipse-relax"), InputError);
  EXPECT_THROW(parse_relaxation_times("0.5", "--bias-eclipse-relax"), InputError);
  EXPECT_EQ(parse_relaxation_times("600, 1800", "x"), (std::vector<double>{600.0, 1800.0}));
  // FIT.toml [bias].
  const FitConfig parsed = parse_fit_config(
      "[bias]\nregressors = [\"sun2\", \"sun4\"]\neclipse = true\neclipse_relax_s = [600, 1800.5]\n", "F.toml");
  EXPECT_EQ(parsed.bias.columns, (std::vector<std::string>{"sun2", "sun4"}));
  EXPECT_TRUE(parsed.bias.eclipse);
  EXPECT_EQ(parsed.bias.eclipse_relax_s, (std::vector<double>{600.0, 1800.5}));
  EXPECT_EQ(parse_fit_config("[bias]\nregressors = \"sun3\"\neclipse_relax_s = 900\n", "F.toml").bias.eclipse_relax_s,
            std::vector<double>{900.0});
  EXPECT_THROW(parse_fit_config("[bias]\neclipse_relax_s = -5\n", "F.toml"), InputError);
  EXPECT_THROW(parse_fit_config("[bias]\nregressors = [\"\", \"sun2\"]\n", "F.toml"), InputError);
  EXPECT_TRUE(parse_fit_config("[bias]\nregressors = []\n", "F.toml").bias.columns.empty());
  EXPECT_THROW(parse_fit_config("[bias]\nregressor = \"sun3\"\n", "F.toml"), InputError);
}

}  // namespace
}  // namespace magrec
