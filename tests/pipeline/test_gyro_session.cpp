// The gyro check through the pipeline (pipeline/session.hpp, session_fit.hpp): a simulated
// session whose file also holds a gyro (as SUCHAI-3's does: the magnetometer in nT, the gyro in
// deg/s under other names), the gyro made from the simulation's true ω (ω_D = A ω_B of the true
// misalignment) plus a known constant bias and white noise of known σ; the fit started from the
// truth must give that bias back within 3 σ/√M per axis and an RMS within 10 % of σ (M = 601, so
// the RMS's own scatter is σ/√(2M) ≈ 2.9 % of σ). Also: the samples outside the window are not
// used, the report's inputs record the gyro's role and SHA-256, gyro-check.csv holds the compared
// rates, and a gyro file that does not cover the window is refused naming the file.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <fmt/format.h>

#include "common/aist_case_toml.hpp"
#include "common/cli_runner.hpp"
#include "magrec/core/angle_units.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/sha256.hpp"
#include "magrec/dynamics/device_matrix.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/io/simulation_files.hpp"
#include "magrec/pipeline/session_fit.hpp"
#include "magrec/simulate/simulate_session.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

// 20 min at 2 s of an Aist-like case (the example's orbit and truth), 20 nT of magnetometer noise.
SessionCase gyro_case() {
  const std::string example = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16";
  test::AistCase c;
  c.seed = 7;
  c.sigma_nT = 20.0;
  c.span_min = 20.0;
  c.step_s = 2.0;
  c.bias_nT = "[1200.0, -800.0, 450.0]";
  return parse_session_case(test::aist_case_toml(c), "gyro-case.toml", example);
}

class GyroSession : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("magrec_gyro_session_{}", ::getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(GyroSession, SimulatedGyroBiasAndNoiseAreRecovered) {
  const SessionCase c = gyro_case();
  const SimulatedCase sim = simulate_case(c);
  write_simulated_session(dir_.string(), c, sim.tle, sim.session);
  const SimulatedSession& s = sim.session;
  const Eigen::Matrix3d a = device_matrix(c.truth.gamma_rad, c.truth.alpha_rad, c.truth.beta_rad);
  const Eigen::Vector3d bias_deg_s(0.3, -0.2, 0.05);
  constexpr double kNoise_deg_s = 0.05;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, kNoise_deg_s);

  // One file, SUCHAI-3 style: magnetometer (nT) and gyro (deg/s) under their own names.
  std::string csv = "utc,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n";
  const auto row = [&](double t_s, const Eigen::Vector3d& w_deg_s, const Eigen::Vector3d& h_nT) {
    csv += fmt::format("{},{:.6f},{:.6f},{:.6f},{:.3f},{:.3f},{:.3f}\n", c.t1.plus_seconds(t_s).iso8601(3), w_deg_s[0],
                       w_deg_s[1], w_deg_s[2], h_nT[0], h_nT[1], h_nT[2]);
  };
  for (std::size_t k = 0; k < s.t_s.size(); ++k) {
    Eigen::Vector3d w = a * s.states[k].omega_body_rad_s * kDegPerRad + bias_deg_s;
    for (int i = 0; i < 3; ++i) w[i] += noise(rng);
    row(s.t_s[k], w, s.h_device_nT.col(static_cast<Eigen::Index>(k)));
  }
  // Rows after the window (--to cuts there): rates far off, which must not be compared.
  const double span_s = s.t_s.back();
  for (int k = 1; k <= 5; ++k) row(span_s + 2.0 * k, Eigen::Vector3d(50.0, 50.0, 50.0), s.h_device_nT.col(0));
  const std::string path = (dir_ / "telemetry.csv").string();
  std::ofstream(path, std::ios::binary) << csv;

  SessionFitOptions options;
  FitConfig& config = options.config;
  config.to = c.t1.plus_seconds(span_s);
  config.input.columns = parse_column_map("time=utc,h1=mag_x,h2=mag_y,h3=mag_z");
  config.gyro_file = path;
  config.gyro.columns = parse_gyro_column_map("w1=acc_x,w2=acc_y,w3=acc_z");
  config.gyro.unit = "deg/s";
  options.initial_path = (dir_ / "truth.json").string();
  const Session session = Session::from_files(path, (dir_ / "satellite.tle").string(), config);
  ASSERT_TRUE(session.gyro().has_value());
  EXPECT_EQ(session.gyro()->samples_read, s.t_s.size() + 5);
  EXPECT_EQ(session.gyro()->t_s.size(), s.t_s.size());

  const SessionFit fit = fit_session(session, options);
  ASSERT_TRUE(fit.reconstruction.fit.converged);
  const nlohmann::json report = session_report_json(session, fit, options);
  const nlohmann::json& g = report["gyro_check"];
  const auto m = static_cast<double>(s.t_s.size());
  EXPECT_EQ(g["samples_used"].get<std::size_t>(), s.t_s.size());
  EXPECT_EQ(g["file"], path);
  EXPECT_EQ(g["frame"], "device");
  double sum_squares = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto ei = static_cast<Eigen::Index>(i);
    EXPECT_NEAR(g["bias_deg_s"][i].get<double>(), bias_deg_s[ei], 3.0 * kNoise_deg_s / std::sqrt(m)) << i;
    const double rms = g["rms_deg_s"][i].get<double>();
    EXPECT_NEAR(rms, kNoise_deg_s, 0.1 * kNoise_deg_s) << i;
    EXPECT_GT(g["max_abs_deg_s"][i].get<double>(), 2.0 * rms) << i;  // white noise over 601 samples: ~3σ
    EXPECT_LT(g["max_abs_deg_s"][i].get<double>(), 5.0 * kNoise_deg_s) << i;
    sum_squares += rms * rms;
  }
  EXPECT_NEAR(g["rms_total_deg_s"].get<double>(), std::sqrt(sum_squares), 1e-12);
  EXPECT_TRUE(fit.warnings.empty());  // well inside 0.5 deg/s
  // The gyro shares the measurements' file: recorded with its role and the same bytes.
  ASSERT_EQ(report["inputs"].size(), 4u);
  EXPECT_EQ(report["inputs"][2]["role"], "gyro");
  EXPECT_EQ(report["inputs"][2]["sha256"], sha256_hex(test::slurp(path)));
  EXPECT_EQ(report["options"]["gyro"]["units"], "deg/s");
  EXPECT_EQ(report["options"]["gyro"]["columns"]["w2"], "acc_y");

  // gyro-check.csv: one row per compared sample, gyro − bias and model, deg/s.
  write_session_outputs(session, fit, options, SessionOutputOptions{dir_.string(), std::nullopt, "", {}});
  std::ifstream table(dir_ / "gyro-check.csv");
  std::string header, line;
  std::getline(table, header);
  EXPECT_EQ(header,
            "time,t_s,omega_gyro1_deg_s,omega_gyro2_deg_s,omega_gyro3_deg_s,omega_model1_deg_s,"
            "omega_model2_deg_s,omega_model3_deg_s");
  std::getline(table, line);
  EXPECT_EQ(line.rfind("2013-05-16T20:25:29.000Z,0.000,", 0), 0u) << line;
  std::size_t rows = 1;
  while (std::getline(table, line)) ++rows;
  EXPECT_EQ(rows, s.t_s.size());

  // A gyro 0.8 deg/s off on axis 2 (a ramp: not a bias) is warned of, naming the axis.
  GyroComparison off = *fit.gyro;
  const Eigen::Index n = off.omega_gyro_device_rad_s.cols();
  for (Eigen::Index k = 0; k < n; ++k)
    off.omega_gyro_device_rad_s(1, k) +=
        std::sqrt(3.0) * 0.8 * kRadPerDeg * (2.0 * static_cast<double>(k) / static_cast<double>(n - 1) - 1.0);
  off.rms_rad_s[1] =
      std::sqrt((off.omega_gyro_device_rad_s.row(1) - off.omega_model_device_rad_s.row(1)).squaredNorm() /
                static_cast<double>(n));
  const std::vector<std::string> w = gyro_check_warnings(off, "g.csv");
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("differs from the gyro by 0.8"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("RMS on axis 2 (more than 0.5 deg/s"), std::string::npos) << w[0];
}

TEST_F(GyroSession, AGyroFileThatDoesNotCoverTheWindowIsRefused) {
  const SessionCase c = gyro_case();
  const SimulatedCase sim = simulate_case(c);
  write_simulated_session(dir_.string(), c, sim.tle, sim.session);
  const std::string gyro = (dir_ / "gyro.csv").string();
  FitConfig config;
  config.gyro_file = gyro;
  config.gyro.unit = "rad/s";
  const auto error = [&] {
    try {
      (void)Session::from_files((dir_ / "measurements.csv").string(), (dir_ / "satellite.tle").string(), config);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // A day later.
  std::ofstream(gyro) << "time,w1,w2,w3\n2013-05-17T20:25:29Z,0,0,0\n2013-05-17T20:25:30Z,0,0,0\n";
  std::string e = error();
  EXPECT_NE(e.find(gyro + ": time: 0 of the gyro's 2 samples (2013-05-17T20:25:29.000Z .. 2013-05-17T20:25:30.000Z) "
                          "are inside the fitted window 2013-05-16T20:25:29.000Z .. 2013-05-16T20:45:29.000Z"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("does not cover the session"), std::string::npos) << e;
  // One sample inside is not a comparison either.
  std::ofstream(gyro) << "time,w1,w2,w3\n2013-05-16T20:45:29Z,0,0,0\n2013-05-16T20:45:30Z,0,0,0\n";
  EXPECT_NE(error().find("1 of the gyro's 2 samples"), std::string::npos) << error();
  // Degrees read as radians: beyond any gyro.
  std::ofstream(gyro) << "time,w1,w2,w3\n2013-05-16T20:30:00Z,3000,0,0\n2013-05-16T20:30:01Z,0,0,0\n";
  e = error();
  EXPECT_NE(e.find(gyro + ":2: w1,w2,w3: a rate of 3000 rad/s"), std::string::npos) << e;
  // A missing file names itself.
  config.gyro_file = (dir_ / "none.csv").string();
  EXPECT_NE(error().find("none.csv"), std::string::npos) << error();
}

}  // namespace
}  // namespace magrec
