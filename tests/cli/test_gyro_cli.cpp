// `magrec fit --gyro` run as a program: a session simulated by `magrec simulate`, a gyro file made
// here from its truth.json (ω_D = A ω_B of the true misalignment, plus a known bias, in rad/s
// named by the header), the fit started from the truth. report.json gets "gyro_check" (the bias
// given back, the RMS near zero), gyro-check.csv is written, the summary prints the check's line;
// a gyro that disagrees is warned of on stderr and in report.json without changing the exit code;
// gyro options without a gyro file, or a gyro file without a unit, are exit code 2. With
// --use-gyro (FIT.toml `use = true` under [gyro]) the fit takes the gyro as data: report.json gets
// "gyro_fusion" (the simulated noise and bias given back), the check says it is not independent,
// and the options that cannot go with it are exit code 2.
#include <cmath>
#include <random>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/aist_case_toml.hpp"
#include "common/cli_runner.hpp"
#include "magrec/core/angle_units.hpp"
#include "magrec/dynamics/device_matrix.hpp"
#include "magrec/time/utc_instant.hpp"

using magrec::test::CliTest;
namespace fs = std::filesystem;

namespace {

const std::string kCase = magrec::test::aist_case_toml(3);

class GyroCli : public CliTest {
 protected:
  // The gyro of truth.json's states, each rate scaled by `scale`, plus `bias_rad_s`.
  std::string gyro_csv(double scale, const Eigen::Vector3d& bias_rad_s, double noise_rad_s = 0.0) const {
    std::mt19937_64 rng(77);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::ifstream in(path("sim") / "truth.json");
    const nlohmann::json truth = nlohmann::json::parse(in);
    const auto angle = [&](const char* name) { return truth["parameters"][name]["value"].get<double>(); };
    const Eigen::Matrix3d a = magrec::device_matrix(angle("gamma"), angle("alpha"), angle("beta"));
    const magrec::UtcInstant t1 = magrec::UtcInstant::parse(truth["t1"].get<std::string>());
    std::string csv = "time,w1 [rad/s],w2 [rad/s],w3 [rad/s]\n";
    const auto& states = truth["states"];
    for (std::size_t k = 0; k < states["t_s"].size(); ++k) {
      const auto& w = states["omega_rad_s"][k];
      const Eigen::Vector3d w_body(w[0].get<double>(), w[1].get<double>(), w[2].get<double>());
      Eigen::Vector3d g = scale * (a * w_body) + bias_rad_s;
      for (int i = 0; i < 3 && noise_rad_s > 0.0; ++i) g[i] += noise_rad_s * normal(rng);
      csv += fmt::format("{},{:.12g},{:.12g},{:.12g}\n", t1.plus_seconds(states["t_s"][k].get<double>()).iso8601(3),
                         g[0], g[1], g[2]);
    }
    return csv;
  }
  std::string fit_args(const std::string& out) const {
    return "fit --no-plot --tle " + (path("sim") / "satellite.tle").string() + " --measurements " +
           (path("sim") / "measurements.csv").string() + " --initial " + (path("sim") / "truth.json").string() +
           " --out " + path(out).string();
  }
};

TEST_F(GyroCli, GyroCheckReachesTheReportTheTableAndTheSummary) {
  write("case.toml", kCase);
  ASSERT_EQ(run("simulate --config " + path("case.toml").string() + " --out " + path("sim").string()).exit_code, 0);
  const Eigen::Vector3d bias = Eigen::Vector3d(0.125, -0.06, 0.03) * magrec::kRadPerDeg;  // 3 decimals of deg/s
  write("gyro.csv", gyro_csv(1.0, bias));
  const auto r = run(fit_args("out") + " --gyro " + path("gyro.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("  gyro check: RMS ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("deg/s after a gyro bias (0.125, -0.060, 0.030) deg/s, 121 samples"), std::string::npos)
      << r.out;
  std::ifstream in(path("out") / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  ASSERT_TRUE(report["gyro_check"].is_object()) << report.dump(1);
  const nlohmann::json& g = report["gyro_check"];
  EXPECT_EQ(g["file"], path("gyro.csv").string());
  EXPECT_EQ(g["samples_used"], 121);
  for (const char* key : {"bias_deg_s", "rms_deg_s", "max_abs_deg_s"}) EXPECT_EQ(g[key].size(), 3u) << key;
  // The gyro is the truth's motion: what remains is the fit's own error, far below 0.01 deg/s.
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(g["bias_deg_s"][i].get<double>(), bias[static_cast<Eigen::Index>(i)] * magrec::kDegPerRad, 1e-3) << i;
    EXPECT_LT(g["rms_deg_s"][i].get<double>(), 1e-2) << i;
  }
  EXPECT_EQ(report["inputs"][2]["role"], "gyro");
  EXPECT_EQ(report["options"]["gyro"]["units"], nullptr);  // from the header
  EXPECT_TRUE(fs::exists(path("out") / "gyro-check.csv"));
  EXPECT_EQ(r.err.find("gyro check"), std::string::npos) << r.err;

  // Without --gyro the report says so, and the table of the earlier fit is gone.
  const auto plain = run(fit_args("out"));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  std::ifstream again(path("out") / "report.json");
  EXPECT_TRUE(nlohmann::json::parse(again)["gyro_check"].is_null());
  EXPECT_FALSE(fs::exists(path("out") / "gyro-check.csv"));
}

TEST_F(GyroCli, ADisagreeingGyroIsWarnedOfAndBadGyroOptionsAreExitTwo) {
  write("case.toml", kCase);
  ASSERT_EQ(run("simulate --config " + path("case.toml").string() + " --out " + path("sim").string()).exit_code, 0);
  // Rates 30 % too large (~1.2 deg/s of ~3.7 deg/s): not a bias, a warning on each axis that moves enough.
  write("gyro.csv", gyro_csv(1.3, Eigen::Vector3d::Zero()));
  const auto r = run(fit_args("out") + " --gyro " + path("gyro.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.err.find("magrec: warning: gyro check (" + path("gyro.csv").string() +
                       "): the reconstructed angular velocity differs from the gyro by "),
            std::string::npos)
      << r.err;
  std::ifstream in(path("out") / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  bool warned = false;
  for (const auto& w : report["warnings"])
    warned = warned || w.get<std::string>().find("gyro check") != std::string::npos;
  EXPECT_TRUE(warned) << report["warnings"].dump();

  const auto no_file = run(fit_args("out2") + " --gyro-units deg/s");
  EXPECT_EQ(no_file.exit_code, 2);
  EXPECT_NE(no_file.err.find("--gyro-units: describes a gyro file, but none is given: add --gyro FILE"),
            std::string::npos)
      << no_file.err;
  write("bare.csv", "time,w1,w2,w3\n2013-05-16T20:25:29Z,0,0,0\n");
  const auto no_unit = run(fit_args("out2") + " --gyro " + path("bare.csv").string());
  EXPECT_EQ(no_unit.exit_code, 2);
  EXPECT_NE(no_unit.err.find(path("bare.csv").string() + ":1: w1: the unit of w1 is not in the header"),
            std::string::npos)
      << no_unit.err;
  const auto bad_unit = run(fit_args("out2") + " --gyro " + path("bare.csv").string() + " --gyro-units rpm");
  EXPECT_EQ(bad_unit.exit_code, 2);
  EXPECT_NE(bad_unit.err.find("unknown rate unit 'rpm' (deg/s, rad/s)"), std::string::npos) << bad_unit.err;
}

TEST_F(GyroCli, UseGyroFitsItsRatesWithTheirOwnNoiseAndBias) {
  write("case.toml", kCase);
  ASSERT_EQ(run("simulate --config " + path("case.toml").string() + " --out " + path("sim").string()).exit_code, 0);
  const Eigen::Vector3d bias = Eigen::Vector3d(0.2, -0.1, 0.05) * magrec::kRadPerDeg;
  const double noise_deg_s = 0.02;
  write("gyro.csv", gyro_csv(1.0, bias, noise_deg_s * magrec::kRadPerDeg));
  const auto r = run(fit_args("out") + " --gyro " + path("gyro.csv").string() + " --use-gyro");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("  gyro as data: sigma "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  gyro check (not independent: fitted): RMS ("), std::string::npos) << r.out;
  std::ifstream in(path("out") / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  const nlohmann::json& f = report["gyro_fusion"];
  ASSERT_TRUE(f.is_object()) << report.dump(1);
  EXPECT_EQ(f["samples"], 121);
  EXPECT_EQ(f["frame"], "device");
  // 363 residual components: the noise estimate's relative spread is ~4 %.
  EXPECT_NEAR(f["sigma_deg_s"].get<double>(), noise_deg_s, 0.15 * noise_deg_s);
  EXPECT_EQ(f["sigma_source"].get<std::string>().rfind("estimated", 0), 0u) << f["sigma_source"];
  for (std::size_t i = 0; i < 3; ++i) {
    const double b = bias[static_cast<Eigen::Index>(i)] * magrec::kDegPerRad;
    EXPECT_NEAR(f["bias_deg_s"][i].get<double>(), b, 3.0 * f["bias_sigma_deg_s"][i].get<double>()) << i;
    EXPECT_GT(f["bias_sigma_deg_s"][i].get<double>(), 0.0) << i;
  }
  EXPECT_NEAR(f["weight_nT_per_deg_s"].get<double>(), report["sigma_nT"].get<double>() / f["sigma_deg_s"].get<double>(),
              1e-3 * f["weight_nT_per_deg_s"].get<double>());
  for (const char* name : {"omega1", "omega2", "omega3"}) {
    const nlohmann::json& p = f["parameters"][name];
    EXPECT_LT(p["sigma"].get<double>(), p["sigma_magnetometer_only"].get<double>()) << name;
  }
  EXPECT_EQ(report["gyro_check"]["independent"], false);
  EXPECT_EQ(report["options"]["gyro"]["use"], true);
  EXPECT_EQ(report["options"]["gyro"]["sigma_deg_s"], "estimated");

  // The same from FIT.toml, with the noise given: it is kept, and said to be given.
  write("fit.toml", "[gyro]\nfile = \"" + path("gyro.csv").string() + "\"\nuse = true\nsigma_deg_s = 0.02\n");
  const auto given = run(fit_args("out2") + " --config " + path("fit.toml").string());
  ASSERT_EQ(given.exit_code, 0) << given.out << given.err;
  std::ifstream in2(path("out2") / "report.json");
  const nlohmann::json g = nlohmann::json::parse(in2)["gyro_fusion"];
  EXPECT_DOUBLE_EQ(g["sigma_deg_s"].get<double>(), 0.02);
  EXPECT_EQ(g["sigma_source"], "given");
  EXPECT_NEAR(g["residual_sigma_deg_s"].get<double>(), noise_deg_s, 0.15 * noise_deg_s);

  // What cannot be done: no gyro to use, a noise without its use, and the time offset with it.
  const auto none = run(fit_args("out3") + " --use-gyro");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("--use-gyro: needs the gyro's rates: give --gyro FILE"), std::string::npos) << none.err;
  const auto sigma_only = run(fit_args("out3") + " --gyro " + path("gyro.csv").string() + " --gyro-sigma 0.02");
  EXPECT_EQ(sigma_only.exit_code, 2);
  EXPECT_NE(sigma_only.err.find("--gyro-sigma: has no effect without --use-gyro"), std::string::npos) << sigma_only.err;
  const auto negative = run(fit_args("out3") + " --gyro " + path("gyro.csv").string() + " --use-gyro --gyro-sigma -1");
  EXPECT_EQ(negative.exit_code, 2);
  EXPECT_NE(negative.err.find("--gyro-sigma: must be > 0 deg/s"), std::string::npos) << negative.err;
  const auto offset =
      run(fit_args("out3") + " --gyro " + path("gyro.csv").string() + " --use-gyro --estimate-time-offset");
  EXPECT_EQ(offset.exit_code, 2);
  EXPECT_NE(offset.err.find("cannot be combined with --estimate-time-offset"), std::string::npos) << offset.err;
}

}  // namespace
