// The pipeline's Session and fit_session (pipeline/session.hpp, session_fit.hpp): the window and
// its checks, from_series against from_files, the report's "inputs" (SHA-256 against Python's
// hashlib) and "options", and a report that reproduces itself when given back as the start.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "common/cli_runner.hpp"
#include "magrec/core/error.hpp"
#include "magrec/pipeline/session_fit.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;
const std::string kSessionDir = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16/session";

std::string python_sha256(const std::string& path) {
  const std::string command =
      "/usr/bin/python3 -c \"import hashlib,sys; print(hashlib.sha256(open(sys.argv[1],'rb').read()).hexdigest())\" " +
      path;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  std::array<char, 128> line{};
  if (!pipe || fgets(line.data(), line.size(), pipe.get()) == nullptr) return "";
  std::string s(line.data());
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

FitConfig window_config() {
  FitConfig c;
  c.from = UtcInstant::parse("2013-05-16T20:30:00Z");
  c.to = UtcInstant::parse("2013-05-16T20:50:00Z");
  return c;
}

TEST(Session, WindowChecksAndTheSameSessionFromArrays) {
  const FitConfig config = window_config();
  const Session s = Session::from_files(kSessionDir + "/measurements.csv", kSessionDir + "/satellite.tle", config);
  ASSERT_GT(s.measurements().size(), 100u);
  EXPECT_GE(s.t1().seconds_since(*config.from), 0.0);
  EXPECT_LE(s.measurements().time.back().seconds_since(*config.to), 0.0);
  EXPECT_EQ(s.t_s().front(), 0.0);
  EXPECT_EQ(s.line_of(0), static_cast<int>(s.first_row()) + 2);  // header on line 1
  // The same data from memory: the same window and field along it.
  MeasurementSeries all = read_measurements_csv(kSessionDir + "/measurements.csv");
  all.line.clear();
  const Session t = Session::from_series(all, read_tle_file(kSessionDir + "/satellite.tle"), config, "sat");
  ASSERT_EQ(t.measurements().size(), s.measurements().size());
  EXPECT_EQ(t.line_of(0), 0);
  Eigen::Vector3d r1, h1, r2, h2;
  s.environment()->evaluate(100.0, r1, h1);
  t.environment()->evaluate(100.0, r2, h2);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(h1[i], h2[i]);
  EXPECT_TRUE(t.inputs().empty());
  // Times that do not increase are refused with the line.
  MeasurementSeries bad = all;
  std::swap(bad.time[5], bad.time[6]);
  bad.line = read_measurements_csv(kSessionDir + "/measurements.csv").line;
  try {
    Session::from_series(bad, read_tle_file(kSessionDir + "/satellite.tle"), FitConfig{}, "sat");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(":8: time:"), std::string::npos) << e.what();
  }
}

TEST(Session, ReportRecordsInputsAndOptionsAndReproducesItself) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("magrec_session_{}", ::getpid());
  fs::create_directories(dir);
  SessionFitOptions options;
  options.config = window_config();
  options.config.options.fixed = FixedParameters::parse("beta=-0.19");
  options.initial_path = kSessionDir + "/truth.json";
  const Session s =
      Session::from_files(kSessionDir + "/measurements.csv", kSessionDir + "/satellite.tle", options.config);
  const SessionFit fit = fit_session(s, options);
  const nlohmann::json report = session_report_json(s, fit, options);
  ASSERT_EQ(report["inputs"].size(), 3u);
  EXPECT_EQ(report["inputs"][0]["role"], "measurements");
  EXPECT_EQ(report["inputs"][0]["sha256"], python_sha256(kSessionDir + "/measurements.csv"));
  EXPECT_EQ(report["inputs"][1]["sha256"], python_sha256(kSessionDir + "/satellite.tle"));
  EXPECT_EQ(report["inputs"][2]["role"], "initial");
  EXPECT_EQ(report["inputs"][0]["bytes"].get<std::size_t>(), fs::file_size(kSessionDir + "/measurements.csv"));
  EXPECT_EQ(report["options"]["fix"]["beta"], -0.19);
  EXPECT_EQ(report["options"]["from"], "2013-05-16T20:30:00.000Z");
  EXPECT_EQ(report["options"]["calibration"], "auto");
  EXPECT_EQ(report["options"]["robust_loss"], "none");
  EXPECT_EQ(report["options"]["start"], "initial file");
  // Given back as the start, the report reproduces itself (the fit is at its minimum).
  write_session_outputs(s, fit, options, SessionOutputOptions{dir.string(), std::nullopt, "", {}});
  SessionFitOptions again = options;
  again.initial_path = (dir / "report.json").string();
  const SessionFit refit = fit_session(s, again);
  for (const char* p : {"lambda", "mu", "gamma", "alpha", "p1", "p2", "p3"}) {
    const double a = report["parameters"][p]["value"].get<double>();
    const double sigma = report["parameters"][p]["sigma"].get<double>();
    const nlohmann::json b = session_report_json(s, refit, again)["parameters"][p];
    EXPECT_NEAR(b["value"].get<double>(), a, 1e-4 * sigma) << p;
    EXPECT_NEAR(b["sigma"].get<double>(), sigma, 1e-4 * sigma) << p;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace magrec
