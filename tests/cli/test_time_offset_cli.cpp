// `magrec fit --estimate-time-offset` run as a program: a session simulated by `magrec simulate`
// (10 min at 5 s, 30 nT) whose time tags are then moved by +2.5 s (the clock runs late: true time =
// tag − 2.5 s). Started from the truth, the fit gives the offset back within 3σ, its report's t1
// is the corrected first time, σ returns to the noise, and the profile's depth Φ(0) − Φ(δ̂t)
// matches its width (a parabola: σ² (δ̂t/σ_δt)²). On the unshifted session the offset found is within 3σ of 0.
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/aist_case_toml.hpp"
#include "common/cli_runner.hpp"
#include "magrec/time/utc_instant.hpp"

using magrec::test::CliTest;

namespace {

const std::string kOffsetCase = magrec::test::aist_case_toml(5);

class TimeOffsetCli : public CliTest {
 protected:
  // measurements.csv with every time tag moved by `shift_s`.
  std::string shifted_csv(double shift_s) const {
    std::ifstream in(path("sim") / "measurements.csv");
    std::string line, out;
    while (std::getline(in, line)) {
      const std::size_t comma = line.find(',');
      if (line.empty() || !std::isdigit(static_cast<unsigned char>(line[0])) || comma == std::string::npos) {
        out += line + "\n";
        continue;
      }
      out +=
          magrec::UtcInstant::parse(line.substr(0, comma)).plus_seconds(shift_s).iso8601(3) + line.substr(comma) + "\n";
    }
    return out;
  }
  std::string fit_args(const std::string& measurements, const std::string& out) const {
    return "fit --no-plot --calibration none --estimate-time-offset --tle " + (path("sim") / "satellite.tle").string() +
           " --measurements " + path(measurements).string() + " --initial " + (path("sim") / "truth.json").string() +
           " --out " + path(out).string();
  }
  nlohmann::json report(const std::string& out) const {
    std::ifstream in(path(out) / "report.json");
    return nlohmann::json::parse(in);
  }
};

TEST_F(TimeOffsetCli, KnownOffsetIsRecovered) {
  write("case.toml", kOffsetCase);
  ASSERT_EQ(run("simulate --config " + path("case.toml").string() + " --out " + path("sim").string()).exit_code, 0);
  write("late.csv", shifted_csv(2.5));
  const auto r = run(fit_args("late.csv", "late"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("  time-tag offset = "), std::string::npos) << r.out;
  const nlohmann::json j = report("late");
  ASSERT_TRUE(j["time_offset"].is_object()) << j.dump(1);
  const double value = j["time_offset"]["value_s"].get<double>(), sigma = j["time_offset"]["sigma_s"].get<double>();
  EXPECT_GT(sigma, 0.0);
  EXPECT_LT(sigma, 0.5);
  EXPECT_NEAR(value, -2.5, 3.0 * sigma);
  // The report's t1 is the first tag + the offset.
  const double t1_shift = magrec::UtcInstant::parse(j["t1"].get<std::string>())
                              .seconds_since(magrec::UtcInstant::parse("2013-05-16T20:25:31.5Z"));
  EXPECT_NEAR(t1_shift, value, 1e-3);
  EXPECT_LT(j["sigma_nT"].get<double>(), 36.0);
  // The profile is a parabola of width σ_δt: Φ(0) − Φ(δ̂t) = σ² (δ̂t/σ_δt)², within 10 %.
  const double phi_zero = j["time_offset"]["profile_s_phi_nT2"][0][1].get<double>();
  const double s2 = std::pow(j["sigma_nT"].get<double>(), 2);
  const double zscore = value / sigma;
  EXPECT_NEAR((phi_zero - j["phi_nT2"].get<double>()) / s2, zscore * zscore, 0.1 * zscore * zscore);
  EXPECT_GT(j["time_offset"]["sigma_nT_without"].get<double>(), j["sigma_nT"].get<double>());
  EXPECT_TRUE(j["options"]["estimate_time_offset"].get<bool>());

  const auto zero = run(fit_args("sim/measurements.csv", "zero"));
  ASSERT_EQ(zero.exit_code, 0) << zero.err;
  const nlohmann::json z = report("zero");
  EXPECT_NEAR(z["time_offset"]["value_s"].get<double>(), 0.0, 3.0 * z["time_offset"]["sigma_s"].get<double>());
  EXPECT_NEAR(z["time_offset"]["sigma_s"].get<double>(), sigma, 0.2 * sigma);
}

}  // namespace
