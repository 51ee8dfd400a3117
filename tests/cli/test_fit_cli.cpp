// `magrec fit` and `magrec simulate` run as programs: one test per documented exit code (0 ok,
// 1 not converged, 2 bad input, 3 numerical failure), the report/motion outputs checked against
// the simulation's truth and docs/design.md §4.3's schema, and a run killed mid-way leaving no partial
// report.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/cli_runner.hpp"

using magrec::test::CliTest;
namespace fs = std::filesystem;

namespace {

const std::string kExample = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16";
const std::string kSession = kExample + "/session";

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

// The example's truth with every parameter and the initial rate perturbed (within the local
// fit's basin: a relative rate error ε turns into a phase error of ε·3.7 deg/s·214 min).
std::string perturbed_initial(double scale) {
  nlohmann::json t = read_json(kSession + "/truth.json");
  for (auto& [k, v] : t["parameters"].items()) v["value"] = v["value"].get<double>() * (1.0 + 0.002 * scale);
  for (auto& w : t["initial_state"]["omega_rad_s"]) w = w.get<double>() * (1.0 + 1e-4 * scale);
  return t.dump();
}

}  // namespace

class FitCli : public CliTest {};

TEST_F(FitCli, ConvergesFromPerturbedStartAndWritesDesignSchema) {
  write("initial.json", perturbed_initial(1.0));
  const auto r = run("fit --no-plot --tle " + kSession + "/satellite.tle --measurements " + kSession +
                     "/measurements.csv --initial " + path("initial.json").string() + " --out " + path("out").string());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const nlohmann::json report = read_json(path("out") / "report.json");
  const nlohmann::json truth = read_json(kSession + "/truth.json");
  for (const char* key : {"N", "t1", "tN", "sigma_nT", "bias_nT", "converged", "iterations", "parameters",
                          "initial_state", "parameter_order", "covariance", "correlation", "tle", "warnings"})
    EXPECT_TRUE(report.contains(key)) << key;
  EXPECT_EQ(report["N"], 2098);
  EXPECT_TRUE(report["converged"].get<bool>());
  EXPECT_NEAR(report["sigma_nT"].get<double>(), 817.0, 817.0 * 4 / std::sqrt(2.0 * 3 * 2098));
  for (const char* k : {"lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"}) {
    const auto& p = report["parameters"][k];
    const double truth_value = truth["parameters"][k]["value"].get<double>();
    EXPECT_LE(std::abs(p["value"].get<double>() - truth_value), 4 * p["sigma"].get<double>()) << k;
    EXPECT_TRUE(p.contains("unit")) << k;
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(report["bias_nT"][i].get<double>(), truth["bias_nT"][i].get<double>(), 200.0) << i;
  // The default rule finds no calibration in data simulated without one.
  EXPECT_EQ(report["calibration"]["mode"], "none");
  EXPECT_EQ(report["calibration"]["chosen_by"].get<std::string>().rfind("default rule: none", 0), 0u)
      << report["calibration"]["chosen_by"];
  const std::size_t k = report["parameter_order"].size();
  EXPECT_EQ(report["covariance"].size(), k);
  EXPECT_EQ(report["correlation"].size(), k);
  // motion.csv: header of docs/design.md §4.4 and one row per measurement.
  std::ifstream motion(path("out") / "motion.csv");
  std::string header, line;
  std::getline(motion, header);
  EXPECT_EQ(header,
            "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,res1,res2,res3,"
            "q_gcrf0,q_gcrf1,q_gcrf2,q_gcrf3,q_lvlh0,q_lvlh1,q_lvlh2,q_lvlh3");
  int rows = 0;
  while (std::getline(motion, line)) ++rows;
  EXPECT_EQ(rows, 2098);
}

TEST_F(FitCli, ExitOneWhenNotConvergedButResultsWritten) {
  write("initial.json", perturbed_initial(1.0));
  const auto r =
      run("fit --no-plot --max-iterations 1 --tle " + kSession + "/satellite.tle --measurements " + kSession +
          "/measurements.csv --initial " + path("initial.json").string() + " --out " + path("out").string());
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("did not converge"), std::string::npos) << r.err;
  const nlohmann::json report = read_json(path("out") / "report.json");
  EXPECT_FALSE(report["converged"].get<bool>());
}

TEST_F(FitCli, EvaluateOnlyWithZeroIterations) {
  const auto r =
      run("fit --no-plot --max-iterations 0 --tle " + kSession + "/satellite.tle --measurements " + kSession +
          "/measurements.csv --initial " + kSession + "/truth.json --out " + path("out").string());
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  const nlohmann::json report = read_json(path("out") / "report.json");
  // At the truth the residual scatter is the simulated noise.
  EXPECT_NEAR(report["sigma_nT"].get<double>(), 817.0, 40.0);
  EXPECT_EQ(report["iterations"], 0);
}

// --calibration and --bias-drift reach the fit and the report (evaluated at the truth: S near I
// within its σ, the drift near 0).
TEST_F(FitCli, CalibrationOptionsReachTheReport) {
  const auto r = run("fit --no-plot --max-iterations 0 --calibration symmetric --bias-drift --tle " + kSession +
                     "/satellite.tle --measurements " + kSession + "/measurements.csv --initial " + kSession +
                     "/truth.json --out " + path("out").string());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("calibration: symmetric"), std::string::npos) << r.out;
  const nlohmann::json c = read_json(path("out") / "report.json")["calibration"];
  EXPECT_EQ(c["mode"], "symmetric");
  EXPECT_EQ(c["bias_drift"], true);
  EXPECT_EQ(c["terms"].size(), 12u);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_LT(std::abs(c["matrix"][i][j].get<double>() - (i == j ? 1.0 : 0.0)),
                4 * c["matrix_sigma"][i][j].get<double>());
      EXPECT_EQ(c["matrix"][i][j], c["matrix"][j][i]);
    }
    EXPECT_LT(std::abs(c["bias_drift_nT_s"][i].get<double>()), 4 * c["bias_drift_sigma_nT_s"][i].get<double>());
  }
  const auto bad = run("fit --no-plot --calibration diagonal --tle " + kSession + "/satellite.tle --measurements " +
                       kSession + "/measurements.csv --out " + path("bad").string());
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
}

// A state given before the first measurement of the interval (here the truth at t1, fitting from
// an hour later) is carried forward with its own parameters: at the truth the residual scatter is
// again the simulated noise (an uncarried state would leave residuals of the field's size, 1e4 nT).
TEST_F(FitCli, InitialStateBeforeTheIntervalIsCarriedForward) {
  const auto r = run("fit --no-plot --max-iterations 0 --from 2013-05-16T21:25:29Z --tle " + kSession +
                     "/satellite.tle --measurements " + kSession + "/measurements.csv --initial " + kSession +
                     "/truth.json --out " + path("out").string());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const nlohmann::json report = read_json(path("out") / "report.json");
  EXPECT_NEAR(report["sigma_nT"].get<double>(), 817.0, 40.0);
  EXPECT_GE(report["initial_state"]["t1"].get<std::string>(), "2013-05-16T21:25:29");
  EXPECT_NE(r.out.find("propagated from 2013-05-16T20:25:29.000Z"), std::string::npos) << r.out;

  // A state given after the first measurement cannot be carried backwards: exit 2, saying so.
  nlohmann::json later = read_json(kSession + "/truth.json");
  later["initial_state"]["t1"] = "2013-05-16T21:00:00Z";
  write("later.json", later.dump());
  const auto back =
      run("fit --no-plot --max-iterations 0 --tle " + kSession + "/satellite.tle --measurements " + kSession +
          "/measurements.csv --initial " + path("later.json").string() + " --out " + path("out2").string());
  EXPECT_EQ(back.exit_code, 2) << back.out << back.err;
  EXPECT_NE(back.err.find("carried forward"), std::string::npos) << back.err;
}

// The same inputs and seed give byte-identical outputs whatever the number of threads (issue 7):
// the whole pipeline, global search included, on the example's first 35 minutes. Its good verdict
// on so few samples is confirmed by further rounds (reconstruct.cpp, needs_confirmation), all
// eight by default (25 s per fit); three rounds run the escalation as well, at 3/8 of the cost.
TEST_F(FitCli, OutputsAreByteIdenticalWhateverTheNumberOfThreads) {
  std::string report[2], motion[2];
  for (int k = 0; k < 2; ++k) {
    const fs::path out = path("threads" + std::to_string(k + 1));
    const auto r = run("fit --no-plot --quiet --seed 7 --search-rounds 3 --threads " + std::to_string(k + 1) +
                       " --to 2013-05-16T21:00:00Z --tle " + kSession + "/satellite.tle --measurements " + kSession +
                       "/measurements.csv --out " + out.string());
    ASSERT_LE(r.exit_code, 1) << r.out << r.err;
    report[k] = magrec::test::slurp(out / "report.json");
    motion[k] = magrec::test::slurp(out / "motion.csv");
  }
  EXPECT_GT(report[0].size(), 1000u);
  EXPECT_EQ(report[0], report[1]);
  EXPECT_GT(motion[0].size(), 1000u);
  EXPECT_EQ(motion[0], motion[1]);
}

TEST_F(FitCli, ExitTwoOnBadInputWithFileAndLine) {
  // Two different rows of one time (identical ones are dropped with a warning).
  write("bad.csv", "time,h1,h2,h3\n2013-05-16T20:25:29Z,1,2,3\n2013-05-16T20:25:29Z,4,5,6\n");
  auto r = run("fit --no-plot --tle " + kSession + "/satellite.tle --measurements " + path("bad.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.csv:3"), std::string::npos) << r.err;
  // Tesla instead of nT is recognised.
  std::string tesla = "time,h1,h2,h3\n";
  for (int i = 0; i < 50; ++i)
    tesla += "2013-05-16T20:" + std::to_string(26 + i / 10) + ":" + std::to_string(10 + i % 10) + "Z,3e-5,1e-5,-2e-5\n";
  write("tesla.csv", tesla);
  r = run("fit --no-plot --tle " + kSession + "/satellite.tle --measurements " + path("tesla.csv").string() +
          " --initial " + kSession + "/truth.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("tesla"), std::string::npos) << r.err;
  // An unknown --fix name.
  r = run("fit --no-plot --fix lambada=1 --tle " + kSession + "/satellite.tle --measurements " + kSession +
          "/measurements.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("lambada"), std::string::npos) << r.err;
}

TEST_F(FitCli, ExitThreeOnNumericalFailure) {
  // A satellite that re-enters during the session: SGP4 error 6 (decayed) is a numerical failure.
  write("decay.tle",
        "1 99998U 24001A   24100.50000000  .50000000  00000-0  50000-1 0  9994\n"
        "2 99998  51.6000  10.0000 0010000  90.0000 270.0000 16.40000000    10\n");
  std::string csv = "time,h1,h2,h3\n";
  for (int hour = 0; hour < 24; ++hour)  // enough samples for the 17 unknowns, so that the orbit fails first
    csv += "2024-04-12T" + std::string(hour < 10 ? "0" : "") + std::to_string(hour) + ":00:00Z,30000,1000,-20000\n";
  write("decay.csv", csv);
  const auto r =
      run("fit --no-plot --tle " + path("decay.tle").string() + " --measurements " + path("decay.csv").string());
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("numerical failure"), std::string::npos) << r.err;
}

TEST_F(FitCli, KilledRunLeavesNoPartialReport) {
  const std::string command = std::string(MAGREC_CLI_PATH) + " fit --no-plot --quiet --tle " + kSession +
                              "/satellite.tle --measurements " + kSession + "/measurements.csv --out " +
                              path("out").string();
  for (int delay_ms : {50, 300, 900}) {
    fs::remove_all(path("out"));
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", ("exec " + command).c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    // Either no report at all, or a complete one (written by rename).
    if (fs::exists(path("out") / "report.json")) {
      EXPECT_NO_THROW(read_json(path("out") / "report.json"));
    }
    if (fs::exists(path("out") / "motion.csv")) {
      std::ifstream motion(path("out") / "motion.csv");
      std::string line;
      int rows = -1;
      while (std::getline(motion, line)) ++rows;
      EXPECT_EQ(rows, 2098);
    }
  }
}
