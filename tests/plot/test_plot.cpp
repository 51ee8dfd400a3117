// Tests of the figure script python/magrec_plot.py and its C++ runner (io/plot_runner.hpp) and
// the `magrec plot` command: on a small synthetic result written here (50 rows of analytic sines,
// docs/design.md §4 formats) the PNGs exist with the expected pixel size (read from the PNG IHDR
// chunk), the PDF exists, and the arrays the script plotted (its --dump-series output) equal the
// numbers written to report.json and motion.csv (measured − bias = h_model + res − bias, model −
// bias, residuals, minutes from t1, angles, rates, correlation). Malformed inputs give exit code 2
// with file:line; a missing matplotlib gives the "apt-get install python3-matplotlib" message.
// Skipped (GTEST_SKIP) only when /usr/bin/python3 cannot import matplotlib.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "magrec/io/plot_runner.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

constexpr int kRows = 50;
constexpr double kStep_s = 6.0;
constexpr double kBias_nT[3] = {150.0, -320.0, 45.5};

fs::path fresh_directory() {
  std::string pattern = (fs::temp_directory_path() / "magrec_plot_XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  return fs::path(pattern);
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The synthetic motion: row k at t = k·6 s after t1 = 2020-03-04T05:06:07.250Z.
struct Row {
  std::string time;
  double q[4], omega[3], psi, theta, phi, delta, h_model[3], res[3];
};

std::vector<Row> synthetic_rows() {
  std::vector<Row> rows;
  for (int k = 0; k < kRows; ++k) {
    const double t = kStep_s * k;
    Row r{};
    const int total_ms = 7250 + static_cast<int>(t * 1000.0);
    const int minutes = 6 + total_ms / 60000;
    const int ms = total_ms % 60000;
    r.time = fmt::format("2020-03-04T05:{:02d}:{:02d}.{:03d}Z", minutes, ms / 1000, ms % 1000);
    const double a = 0.01 * t;
    r.q[0] = std::cos(a);
    r.q[1] = std::sin(a);
    r.q[2] = 0.0;
    r.q[3] = 0.0;
    for (int i = 0; i < 3; ++i) r.omega[i] = 0.5 * std::sin(0.02 * t + i);
    r.psi = std::remainder(40.0 + 2.5 * t, 360.0);  // wraps through ±180
    r.theta = 60.0 + 10.0 * std::sin(0.01 * t);
    r.phi = std::remainder(-100.0 - 4.0 * t, 360.0);
    r.delta = 90.0 + 45.0 * std::cos(0.015 * t);
    for (int i = 0; i < 3; ++i) {
      r.h_model[i] = 20000.0 * std::sin(0.004 * t + 1.1 * i) + kBias_nT[i];
      r.res[i] = 300.0 * std::sin(1.7 * k + 2.3 * i);
    }
    rows.push_back(r);
  }
  return rows;
}

void write_result(const fs::path& dir, const std::vector<Row>& rows) {
  std::string csv = "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,res1,res2,res3\n";
  for (const Row& r : rows) {
    csv += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},"
                       "{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n",
                       r.time, r.q[0], r.q[1], r.q[2], r.q[3], r.omega[0], r.omega[1], r.omega[2], r.psi, r.theta,
                       r.phi, r.delta, r.h_model[0], r.h_model[1], r.h_model[2], r.res[0], r.res[1], r.res[2]);
  }
  write_text(dir / "motion.csv", csv);
  nlohmann::json report = {
      {"N", kRows},
      {"t1", rows.front().time},
      {"tN", rows.back().time},
      {"sigma_nT", 212.5},
      {"bias_nT", {kBias_nT[0], kBias_nT[1], kBias_nT[2]}},
      {"converged", true},
      {"iterations", 7},
      {"parameters",
       {{"lambda", {{"value", 1.226}, {"sigma", 0.00042}, {"unit", "1"}}},
        {"mu", {{"value", 0.306}, {"sigma", 0.00045}, {"unit", "1"}}},
        {"gamma", {{"value", 0.024}, {"sigma", nullptr}, {"unit", "rad"}}}}},
      {"parameter_order", {"lambda", "mu", "omega1"}},
      {"correlation", {{1.0, -0.25, 0.5}, {-0.25, 1.0, 0.125}, {0.5, 0.125, 1.0}}},
      {"warnings", nlohmann::json::array()},
  };
  write_text(dir / "report.json", report.dump(2));
}

// Width and height from a PNG's IHDR chunk (bytes 16-23, big-endian), after checking the signature.
std::array<unsigned, 2> png_size(const fs::path& path) {
  const std::string bytes = slurp(path);
  if (bytes.size() < 24 || bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || bytes.compare(12, 4, "IHDR") != 0)
    return {0, 0};
  const auto be32 = [&](std::size_t at) {
    unsigned v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  return {be32(16), be32(20)};
}

class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static const bool available = matplotlib_available();  // checked once per test run
    if (!available) GTEST_SKIP() << "/usr/bin/python3 cannot import matplotlib";
    dir_ = fresh_directory();
    rows_ = synthetic_rows();
    write_result(dir_, rows_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_;
  std::vector<Row> rows_;
};

TEST_F(PlotTest, FiguresHaveTheExpectedSizeAndPlotTheReportNumbers) {
  ASSERT_FALSE(plot_script_path().empty());
  const std::string dump = (dir_ / "series.json").string();
  const PlotRun run = run_plot_script(dir_.string(), "", dump);
  ASSERT_TRUE(run.ok) << run.message << "\n" << run.output;
  EXPECT_EQ(run.exit_code, 0);

  // 16 x 10 in at 120 dpi, 7.5 x 6.5 in at 120 dpi.
  const auto fit = png_size(dir_ / "fit.png");
  EXPECT_EQ(fit[0], 1920u);
  EXPECT_EQ(fit[1], 1200u);
  const auto corr = png_size(dir_ / "correlation.png");
  EXPECT_EQ(corr[0], 900u);
  EXPECT_EQ(corr[1], 780u);
  EXPECT_EQ(slurp(dir_ / "fit.pdf").substr(0, 5), "%PDF-");
  EXPECT_GT(fs::file_size(dir_ / "fit.png"), 20000u);  // not a blank canvas

  const nlohmann::json s = nlohmann::json::parse(slurp(dump));
  EXPECT_EQ(s["N"], kRows);
  EXPECT_EQ(s["t1"], rows_.front().time);
  EXPECT_DOUBLE_EQ(s["sigma_nT"].get<double>(), 212.5);
  EXPECT_NE(s["title"].get<std::string>().find("= 50,"), std::string::npos) << s["title"];
  EXPECT_NE(s["title"].get<std::string>().find("4.9 min"), std::string::npos) << s["title"];  // 49 · 6 s
  EXPECT_NE(s["title"].get<std::string>().find("212 nT"), std::string::npos) << s["title"];   // σ, "%.0f" (round half even)
  ASSERT_EQ(s["t_min"].size(), static_cast<std::size_t>(kRows));
  double max_error = 0.0;
  const auto near = [&](double got, double expected, double tol, const std::string& what) {
    max_error = std::max(max_error, std::abs(got - expected));
    EXPECT_NEAR(got, expected, tol) << what;
  };
  for (int k = 0; k < kRows; ++k) {
    const Row& r = rows_[static_cast<std::size_t>(k)];
    const std::size_t u = static_cast<std::size_t>(k);
    near(s["t_min"][u].get<double>(), kStep_s * k / 60.0, 1e-12, fmt::format("t_min[{}]", k));
    near(s["psi_deg"][u].get<double>(), r.psi, 0.0, "psi");
    near(s["theta_deg"][u].get<double>(), r.theta, 0.0, "theta");
    near(s["phi_deg"][u].get<double>(), r.phi, 0.0, "phi");
    near(s["delta_deg"][u].get<double>(), r.delta, 0.0, "delta");
    for (std::size_t i = 0; i < 3; ++i) {
      near(s["omega_deg_s"][i][u].get<double>(), r.omega[i], 0.0, "omega");
      near(s["model_minus_bias_nT"][i][u].get<double>(), r.h_model[i] - kBias_nT[i], 1e-9, "model - bias");
      near(s["measured_minus_bias_nT"][i][u].get<double>(), r.h_model[i] + r.res[i] - kBias_nT[i], 1e-9,
           "measured - bias");
      near(s["residual_nT"][i][u].get<double>(), r.res[i], 0.0, "residual");
    }
  }
  RecordProperty("max_series_error", std::to_string(max_error));
  EXPECT_EQ(s["parameter_order"], nlohmann::json({"lambda", "mu", "omega1"}));
  EXPECT_EQ(s["correlation"][0][1].get<double>(), -0.25);
  EXPECT_EQ(s["correlation"][2][0].get<double>(), 0.5);
  // No temporary files left behind by the atomic writes.
  for (const auto& entry : fs::directory_iterator(dir_))
    EXPECT_EQ(entry.path().extension().string().find("tmp"), std::string::npos) << entry.path();
}

TEST_F(PlotTest, CommandLinePlotWithOutputPrefix) {
  const fs::path out = dir_ / "figs";
  fs::create_directory(out);
  const std::string command = fmt::format("'{}' plot '{}' --out-prefix '{}/run1-' > '{}/log.txt' 2>&1", MAGREC_CLI_PATH,
                                          dir_.string(), out.string(), dir_.string());
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << slurp(dir_ / "log.txt");
  EXPECT_TRUE(fs::exists(out / "run1-fit.png"));
  EXPECT_TRUE(fs::exists(out / "run1-fit.pdf"));
  EXPECT_TRUE(fs::exists(out / "run1-correlation.png"));
  EXPECT_FALSE(fs::exists(dir_ / "fit.png"));
}

TEST_F(PlotTest, MalformedInputIsExitCode2WithFileAndLine) {
  // Row 10 of the data (line 11 of the file) gets a bad psi.
  std::string csv = slurp(dir_ / "motion.csv");
  std::size_t at = 0;
  for (int line = 1; line < 11; ++line) at = csv.find('\n', at) + 1;
  const std::size_t psi_at = [&] {
    std::size_t p = at;
    for (int comma = 0; comma < 8; ++comma) p = csv.find(',', p) + 1;
    return p;
  }();
  csv.replace(psi_at, csv.find(',', psi_at) - psi_at, "abc");
  write_text(dir_ / "motion.csv", csv);
  PlotRun run = run_plot_script(dir_.string());
  EXPECT_FALSE(run.ok);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("motion.csv:11: psi: not a number"), std::string::npos) << run.output;

  // Through the command line: exit code 2 and the same message.
  const std::string command =
      fmt::format("'{}' plot '{}' > '{}/log.txt' 2>&1", MAGREC_CLI_PATH, dir_.string(), dir_.string());
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(slurp(dir_ / "log.txt").find("motion.csv:11: psi: not a number"), std::string::npos);

  // report.json: missing key, invalid JSON, missing file.
  write_text(dir_ / "report.json", "{\"N\": 50, \"t1\": \"2020-03-04T05:06:07.250Z\", \"bias_nT\": [0, 0, 0]}");
  run = run_plot_script(dir_.string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("report.json: missing key \"sigma_nT\""), std::string::npos) << run.output;
  write_text(dir_ / "report.json", "{\n\"N\": 50,\n\"t1\" 3\n}");
  run = run_plot_script(dir_.string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("report.json:3: not valid JSON"), std::string::npos) << run.output;
  fs::remove(dir_ / "report.json");
  run = run_plot_script(dir_.string());
  EXPECT_EQ(run.exit_code, 2);
  const std::string missing =
      fmt::format("'{}' plot '{}' > /dev/null 2>&1", MAGREC_CLI_PATH, (dir_ / "no-such-dir").string());
  const int missing_status = std::system(missing.c_str());
  EXPECT_EQ(WEXITSTATUS(missing_status), 2);
}

TEST_F(PlotTest, MissingMatplotlibSaysHowToGetTheFigure) {
  // A matplotlib package that cannot be imported, put first on the path of the child python.
  const fs::path fake = dir_ / "fake-site";
  fs::create_directories(fake / "matplotlib");
  write_text(fake / "matplotlib" / "__init__.py", "raise ImportError('simulated: no matplotlib')\n");
  const char* old = std::getenv("PYTHONPATH");
  const std::string saved = old != nullptr ? old : "";
  setenv("PYTHONPATH", fake.c_str(), 1);
  std::string message;
  const bool ok = render_figures(dir_.string(), &message);
  const bool available = matplotlib_available();
  // `magrec plot` says the same and exits 3, as a missing tool rather than an internal error.
  const fs::path err = dir_ / "plot-stderr.txt";
  const int status = std::system(
      fmt::format("'{}' plot '{}' > /dev/null 2> '{}'", MAGREC_CLI_PATH, dir_.string(), err.string()).c_str());
  const std::string cli_err = slurp(err);
  if (old != nullptr) {
    setenv("PYTHONPATH", saved.c_str(), 1);
  } else {
    unsetenv("PYTHONPATH");
  }
  EXPECT_FALSE(ok);
  EXPECT_FALSE(available);
  EXPECT_NE(message.find("apt-get install python3-matplotlib"), std::string::npos) << message;
  EXPECT_NE(message.find("magrec plot " + dir_.string()), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(dir_ / "fit.png"));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  EXPECT_NE(cli_err.find("python3-matplotlib"), std::string::npos) << cli_err;
  EXPECT_EQ(cli_err.find("internal error"), std::string::npos) << cli_err;
}

TEST(PlotScript, LookupOrderHonoursMagrecPythonDir) {
  const std::string source = plot_script_path();
  ASSERT_FALSE(source.empty());
  EXPECT_EQ(fs::path(source).filename(), "magrec_plot.py");
  const fs::path dir = fresh_directory();
  fs::copy_file(source, dir / "magrec_plot.py");
  setenv("MAGREC_PYTHON_DIR", dir.c_str(), 1);
  EXPECT_EQ(plot_script_path(), (dir / "magrec_plot.py").string());
  unsetenv("MAGREC_PYTHON_DIR");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace magrec
