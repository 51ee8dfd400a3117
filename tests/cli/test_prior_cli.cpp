// `magrec fit --prior` run as a program on a session simulated by `magrec simulate` (the gyro CLI
// test's case, 10 min at 5 s, 30 nT), started from its truth: report.json's "priors" block holds
// the prior, the posterior and the data's own σ (the posterior σ below both), the summary prints
// them, the same prior from FIT.toml gives the same numbers, and bad priors are exit code 2 with
// the option and the item named.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/aist_case_toml.hpp"
#include "common/cli_runner.hpp"

using magrec::test::CliTest;

namespace {

const std::string kPriorCase = magrec::test::aist_case_toml(3);

class PriorCli : public CliTest {
 protected:
  std::string fit_args(const std::string& out) const {
    return "fit --no-plot --calibration none --tle " + (path("sim") / "satellite.tle").string() + " --measurements " +
           (path("sim") / "measurements.csv").string() + " --initial " + (path("sim") / "truth.json").string() +
           " --out " + path(out).string();
  }
  nlohmann::json report(const std::string& out) const {
    std::ifstream in(path(out) / "report.json");
    return nlohmann::json::parse(in);
  }
};

TEST_F(PriorCli, PriorReachesTheReportAndTheSummary) {
  write("case.toml", kPriorCase);
  ASSERT_EQ(run("simulate --config " + path("case.toml").string() + " --out " + path("sim").string()).exit_code, 0);
  const auto plain = run(fit_args("plain"));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const double sigma_data = report("plain")["parameters"]["lambda"]["sigma"].get<double>();

  // A prior as tight as the data: the posterior σ is 1/√2 of either.
  const std::string prior = fmt::format("lambda=1.226:{:.6g}", sigma_data);
  const auto r = run(fit_args("out") + " --prior " + prior);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("  priors (weighed with sigma "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("    lambda = "), std::string::npos) << r.out;
  const nlohmann::json j = report("out");
  ASSERT_TRUE(j["priors"].is_object()) << j.dump(1);
  EXPECT_EQ(j["priors"]["given"][0], prior);
  const nlohmann::json& t = j["priors"]["parameters"]["lambda"];
  EXPECT_DOUBLE_EQ(t["prior_value"].get<double>(), 1.226);
  EXPECT_NEAR(t["sigma_data_only"].get<double>(), sigma_data, 0.01 * sigma_data);
  EXPECT_NEAR(t["sigma"].get<double>(), sigma_data / std::sqrt(2.0), 0.02 * sigma_data);
  EXPECT_NEAR(t["prior_share"].get<double>(), 0.5, 0.02);
  EXPECT_DOUBLE_EQ(t["sigma"].get<double>(), j["parameters"]["lambda"]["sigma"].get<double>());
  EXPECT_FALSE(j["priors"]["agreement"]["conflict"].get<bool>());
  EXPECT_TRUE(report("plain")["priors"].is_null());

  // The same prior from FIT.toml.
  write("FIT.toml", "[fit]\nprior = [\"" + prior + "\"]\n");
  const auto from_file = run(fit_args("file") + " --config " + path("FIT.toml").string());
  ASSERT_EQ(from_file.exit_code, 0) << from_file.err;
  EXPECT_DOUBLE_EQ(report("file")["priors"]["parameters"]["lambda"]["sigma"].get<double>(), t["sigma"].get<double>());
}

TEST_F(PriorCli, BadPriorsAreExitTwo) {
  write("case.toml", kPriorCase);
  ASSERT_EQ(run("simulate --config " + path("case.toml").string() + " --out " + path("sim").string()).exit_code, 0);
  const auto zero = run(fit_args("out") + " --prior lambda=1.2:0");
  EXPECT_EQ(zero.exit_code, 2);
  EXPECT_NE(zero.err.find("--prior"), std::string::npos) << zero.err;
  EXPECT_NE(zero.err.find("sigma 0 must be > 0"), std::string::npos) << zero.err;
  const auto held = run(fit_args("out") + " --prior lambda=1.2:0.1 --fix lambda=1.226");
  EXPECT_EQ(held.exit_code, 2);
  EXPECT_NE(held.err.find("'lambda' has a prior (lambda=1.2:0.1) but is held fixed"), std::string::npos) << held.err;
  write("FIT.toml", "[fit]\nprior = \"theta1=0:1\"\n");
  const auto file = run(fit_args("out") + " --config " + path("FIT.toml").string());
  EXPECT_EQ(file.exit_code, 2);
  EXPECT_NE(file.err.find("FIT.toml"), std::string::npos) << file.err;
  EXPECT_NE(file.err.find("fit.prior"), std::string::npos) << file.err;
}

}  // namespace
