// Tests of the figure script python/magrec_plot.py and its C++ runner (io/plot_runner.hpp) and
// the `magrec plot` command: on a small synthetic result written here (50 rows of analytic sines,
// docs/design.md §4 formats) the PNGs exist with the expected pixel size (read from the PNG IHDR
// chunk), the PDF exists, and the arrays the script plotted (its --dump-series output) equal the
// numbers written to report.json and motion.csv (measured − bias = h_model + res − bias, model −
// bias, residuals, minutes from t1, angles, rates, correlation). Malformed inputs give exit code 2
// with file:line; a missing matplotlib gives the "apt-get install python3-matplotlib" message.
// The texts drawn (--dump-texts) say the verdict of report.json's "diagnostics" in words (a red
// "SUSPECT: <reason>" banner), label undetermined parameters, and give the gyro check's RMS; old
// reports without these keys still plot. The display decimation keeps, in every pixel column and
// unbroken run, the first, last, smallest and largest sample, checked against a brute force
// here, on the script's decimation alone and on a 5000-row figure; both CSV readers agree bit for
// bit; a 200 000-row session is drawn (its time is measured by scripts/bench-figures.py). The
// warm start of `magrec fit` (the script loaded while the fit runs) draws fit.png byte for byte
// as a fresh run, leaves quietly when unused, and a script that ended early is a message, not
// SIGPIPE.
// Skipped (GTEST_SKIP) only when /usr/bin/python3 cannot import matplotlib.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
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
  std::string csv =
      "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,res1,res2,res3\n";
  for (const Row& r : rows) {
    csv += fmt::format(
        "{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},"
        "{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n",
        r.time, r.q[0], r.q[1], r.q[2], r.q[3], r.omega[0], r.omega[1], r.omega[2], r.psi, r.theta, r.phi, r.delta,
        r.h_model[0], r.h_model[1], r.h_model[2], r.res[0], r.res[1], r.res[2]);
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
  EXPECT_NE(s["title"].get<std::string>().find("212 nT"), std::string::npos)
      << s["title"];  // σ, "%.0f" (round half even)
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

// `magrec fit`'s warm start draws the same fit.png, byte for byte, as the script run afresh; an
// unused warm start leaves nothing behind; a request the script cannot read is exit 2.
TEST_F(PlotTest, WarmStartDrawsTheSameFiguresAndLeavesQuietlyWhenUnused) {
  const PlotRun cold = run_plot_script(dir_.string());
  ASSERT_TRUE(cold.ok) << cold.message;
  const std::string cold_png = slurp(dir_ / "fit.png");
  const std::string cold_correlation = slurp(dir_ / "correlation.png");
  for (const char* name : {"fit.png", "fit.pdf", "correlation.png"}) fs::remove(dir_ / name);
  { PlotWarmStart unused; }  // destroyed before any request: the script leaves, nothing drawn
  EXPECT_FALSE(fs::exists(dir_ / "fit.png"));

  PlotWarmStart warm;
  std::string message;
  ASSERT_TRUE(warm.render(dir_.string(), &message)) << message;
  EXPECT_NE(message.find("fit.png"), std::string::npos) << message;  // the files written, as the cold run lists
  EXPECT_EQ(slurp(dir_ / "fit.png"), cold_png);
  EXPECT_EQ(slurp(dir_ / "correlation.png"), cold_correlation);
  EXPECT_EQ(slurp(dir_ / "fit.pdf").substr(0, 5), "%PDF-");

  // A directory whose name is not UTF-8 (cannot be sent as JSON) is drawn by a fresh script.
  const fs::path latin1 = dir_ / "r\xe9sultat";
  fs::create_directory(latin1);
  for (const char* name : {"report.json", "motion.csv"}) fs::copy_file(dir_ / name, latin1 / name);
  PlotWarmStart for_latin1;
  ASSERT_TRUE(for_latin1.render(latin1.string(), &message)) << message;
  EXPECT_EQ(slurp(latin1 / "fit.png"), cold_png);

  // The script's side of the protocol: anything but a JSON list of strings is refused.
  const fs::path log = dir_ / "request-log.txt";
  const int status = std::system(fmt::format("echo '{{\"dir\": 1}}' | {} '{}' --wait-for-request > '{}' 2>&1",
                                             kPlotPython, plot_script_path(), log.string())
                                     .c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(slurp(log).find("not a JSON list of arguments"), std::string::npos) << slurp(log);
  EXPECT_EQ(WEXITSTATUS(std::system(
                fmt::format("{} '{}' --wait-for-request < /dev/null", kPlotPython, plot_script_path()).c_str())),
            0);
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
  PlotWarmStart figures;  // imports matplotlib while waiting, fails, still takes the request
  const bool ok = figures.render(dir_.string(), &message);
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

// A warm-started script that ended before its request (here one that exits at once with 3):
// the request meets a closed pipe, which must be an error message, not SIGPIPE killing magrec.
TEST(PlotScript, WarmStartWhoseScriptEndedEarlyIsReportedNotFatal) {
  const fs::path dir = fresh_directory();
  write_text(dir / "magrec_plot.py", "import sys\nprint('gone early')\nsys.exit(3)\n");
  setenv("MAGREC_PYTHON_DIR", dir.c_str(), 1);
  PlotWarmStart warm;
  unsetenv("MAGREC_PYTHON_DIR");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // python starts and ends in ~30 ms
  std::string message;
  EXPECT_FALSE(warm.render(dir.string(), &message));
  EXPECT_NE(message.find("exited with code 3"), std::string::npos) << message;
  EXPECT_NE(message.find("gone early"), std::string::npos) << message;
  fs::remove_all(dir);
}

// ----------------------------------------------------------------------------- script runs

// Runs the script with `args` (already quoted), its merged output in `dir`/script-log.txt.
int run_script(const fs::path& dir, const std::string& args, std::string* output = nullptr) {
  const fs::path log = dir / "script-log.txt";
  const std::string command =
      fmt::format("'{}' '{}' {} > '{}' 2>&1", kPlotPython, plot_script_path(), args, log.string());
  const int status = std::system(command.c_str());
  if (output != nullptr) *output = slurp(log);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The texts drawn on fit.png (--dump-texts), joined with newlines, and the whole dump.
struct DrawnTexts {
  nlohmann::json dump;
  std::string fit;
  bool has(const std::string& text) const { return fit.find(text) != std::string::npos; }
};

DrawnTexts draw_and_read_texts(const fs::path& dir) {
  DrawnTexts t;
  std::string out;
  const fs::path file = dir / "texts.json";
  const int code = run_script(dir, fmt::format("'{}' --dump-texts '{}'", dir.string(), file.string()), &out);
  EXPECT_EQ(code, 0) << out;
  if (code != 0) return t;
  t.dump = nlohmann::json::parse(slurp(file));
  for (const auto& entry : t.dump["fit"]) t.fit += entry["text"].get<std::string>() + "\n";
  return t;
}

nlohmann::json read_json(const fs::path& path) { return nlohmann::json::parse(slurp(path)); }

TEST_F(PlotTest, OldStyleReportHasNoVerdictAndSaysFixed) {
  const DrawnTexts t = draw_and_read_texts(dir_);
  EXPECT_TRUE(t.dump["banner"].is_null());
  EXPECT_TRUE(t.dump["verdict"].is_null());
  EXPECT_FALSE(t.has("verdict")) << t.fit;
  EXPECT_FALSE(t.has("SUSPECT")) << t.fit;
  // Without "undetermined"/"fixed" keys a parameter without sigma is "fixed", as before.
  EXPECT_TRUE(t.has("γ = 0.024 (fixed)")) << t.fit;
  EXPECT_TRUE(t.has("λ = 1.22600 (0.00042)")) << t.fit;
  EXPECT_TRUE(fs::exists(dir_ / "fit.pdf"));
  EXPECT_TRUE(fs::exists(dir_ / "correlation.png"));
  EXPECT_FALSE(t.dump["correlation"].empty());
}

// Adds the keys of the newer report.json to the fixture's report.
void add_to_report(const fs::path& dir, const nlohmann::json& keys) {
  nlohmann::json report = read_json(dir / "report.json");
  for (const auto& [k, v] : keys.items()) report[k] = v;
  write_text(dir / "report.json", report.dump(2));
}

const nlohmann::json kSuspectDiagnostics = {
    {"residual_rms_nT", {4031.2, 3900.1, 4102.5}},
    {"lag1_autocorrelation", {0.981, 0.985, 0.974}},
    {"whiteness", {{"test", "Ljung-Box"}, {"lags", 20}, {"statistic", 15000.0}, {"p_value", 1e-30}}},
    {"noise_nT", {{"value", 201.5}, {"per_axis", {200.0, 202.0, 203.0}}, {"method", "local cubic fits"}}},
    {"sigma_ratio", 20.0124},
    {"samples_rejected", 2},
    {"samples_downweighted", 1},
    {"rejected", nlohmann::json::array()},
    {"verdict", "suspect"},
    {"reason", "the residuals are 20 times the noise and correlated in time (lag-1 0.98)"}};

TEST_F(PlotTest, SuspectReportDrawsTheRedBannerAndTheDiagnostics) {
  add_to_report(dir_, {{"diagnostics", kSuspectDiagnostics},
                       {"undetermined", {{{"name", "gamma"}, {"reason", "not excited by this rotation"}}}},
                       {"fixed", nlohmann::json::array()}});
  const DrawnTexts t = draw_and_read_texts(dir_);
  const std::string banner = "SUSPECT: the residuals are 20 times the noise and correlated in time (lag-1 0.98)";
  ASSERT_TRUE(t.dump["banner"].is_object()) << t.dump.dump();
  EXPECT_EQ(t.dump["banner"]["text"], banner);
  EXPECT_EQ(t.dump["verdict"], "suspect");
  // The banner's text is one of the texts drawn on fit.png, white and bold (on the red band).
  bool drawn = false;
  for (const auto& entry : t.dump["fit"]) {
    if (entry["text"] == banner) {
      drawn = true;
      EXPECT_EQ(entry["color"], "#ffffff");
      EXPECT_EQ(entry["fontweight"], "bold");
    }
  }
  EXPECT_TRUE(drawn) << t.fit;
  EXPECT_EQ(t.dump["banner"]["background"], "#c62828");
  // The diagnostics line(s), in words and numbers.
  EXPECT_TRUE(t.has("verdict: SUSPECT")) << t.fit;
  EXPECT_TRUE(t.has("σ_fit = 212 nT")) << t.fit;  // report sigma_nT 212.5, "%.0f" rounds half to even
  EXPECT_TRUE(t.has("noise = 202 nT")) << t.fit;  // 201.5 -> 202 (half to even)
  EXPECT_TRUE(t.has("σ_fit / noise = 20.01")) << t.fit;
  EXPECT_TRUE(t.has("lag-1 autocorrelation 0.98, 0.98, 0.97")) << t.fit;
  EXPECT_TRUE(t.has("2 samples rejected")) << t.fit;
  EXPECT_TRUE(t.has("1 sample down-weighted")) << t.fit;
  // Undetermined parameters are labelled so, not "fixed".
  EXPECT_TRUE(t.has("γ = 0.024 (undetermined)")) << t.fit;
  EXPECT_FALSE(t.has("(fixed)")) << t.fit;
  EXPECT_TRUE(t.has("γ: not excited by this rotation")) << t.fit;
  // The correlation figure says it too.
  bool said = false;
  for (const auto& entry : t.dump["correlation"])
    said = said || entry["text"].get<std::string>().rfind("SUSPECT: ", 0) == 0;
  EXPECT_TRUE(said);
}

TEST_F(PlotTest, GoodVerdictIsSaidWithoutBanner) {
  nlohmann::json good = kSuspectDiagnostics;
  good["verdict"] = "good";
  good["reason"] = "residuals consistent with the noise";
  good["sigma_ratio"] = 1.03;
  add_to_report(dir_, {{"diagnostics", good}, {"undetermined", nlohmann::json::array()}, {"fixed", {"gamma"}}});
  const DrawnTexts t = draw_and_read_texts(dir_);
  EXPECT_TRUE(t.dump["banner"].is_null());
  EXPECT_TRUE(t.has("verdict: good (residuals consistent with the noise)")) << t.fit;
  EXPECT_TRUE(t.has("σ_fit / noise = 1.03")) << t.fit;
  EXPECT_FALSE(t.has("SUSPECT")) << t.fit;
  EXPECT_TRUE(t.has("γ = 0.024 (fixed)")) << t.fit;  // in "fixed": fixed
}

// gyro-check.csv beside motion.csv: every 4th motion time plus 3 s, gyro = model + a known offset per axis.
TEST_F(PlotTest, GyroPanelComparesTheRatesWithTheRmsInTheLegend) {
  constexpr double kOffset_deg_s[3] = {0.0125, -0.05, 0.25};
  std::string csv =
      "time,omega_gyro1_deg_s,omega_gyro2_deg_s,omega_gyro3_deg_s,"
      "omega_model1_deg_s,omega_model2_deg_s,omega_model3_deg_s\n";
  std::vector<double> t_min, gyro1, model3;
  for (int k = 0; k < kRows; k += 4) {
    const double t = kStep_s * k + 3.0;
    const int total_ms = 7250 + static_cast<int>(t * 1000.0);
    const std::string time = fmt::format("2020-03-04T05:{:02d}:{:02d}.{:03d}Z", 6 + total_ms / 60000,
                                         (total_ms % 60000) / 1000, total_ms % 1000);
    double model[3], gyro[3];
    for (int i = 0; i < 3; ++i) {
      model[i] = 2.0 * std::sin(0.01 * t + i);
      gyro[i] = model[i] + kOffset_deg_s[i] * ((k / 4) % 2 == 0 ? 1.0 : -1.0);  // RMS = |offset|
    }
    csv += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", time, gyro[0], gyro[1], gyro[2],
                       model[0], model[1], model[2]);
    t_min.push_back(t / 60.0);
    gyro1.push_back(gyro[0]);
    model3.push_back(model[2]);
  }
  write_text(dir_ / "gyro-check.csv", csv);
  // Without "rms_deg_s" the script computes the RMS from gyro-check.csv: |offset| per axis.
  add_to_report(dir_, {{"gyro_check", {{"file", "gyro-input.csv"}, {"N", t_min.size()}}}});
  const fs::path dump = dir_ / "series.json";
  std::string out;
  ASSERT_EQ(run_script(dir_,
                       fmt::format("'{}' --dump-series '{}' --dump-texts '{}'", dir_.string(), dump.string(),
                                   (dir_ / "texts.json").string()),
                       &out),
            0)
      << out;
  const nlohmann::json s = read_json(dump);
  ASSERT_TRUE(s.contains("gyro"));
  ASSERT_EQ(s["gyro"]["t_min"].size(), t_min.size());
  for (std::size_t k = 0; k < t_min.size(); ++k) {
    EXPECT_NEAR(s["gyro"]["t_min"][k].get<double>(), t_min[k], 1e-12);
    EXPECT_EQ(s["gyro"]["gyro_deg_s"][0][k].get<double>(), gyro1[k]);
    EXPECT_EQ(s["gyro"]["model_deg_s"][2][k].get<double>(), model3[k]);
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(s["gyro"]["rms_deg_s"][static_cast<std::size_t>(i)].get<double>(), std::abs(kOffset_deg_s[i]), 1e-15);
  EXPECT_EQ(s["gyro"]["rms_source"], "gyro-check.csv");
  std::string texts;
  const nlohmann::json drawn = read_json(dir_ / "texts.json");
  for (const auto& e : drawn["fit"]) texts += e["text"].get<std::string>() + "\n";
  EXPECT_NE(texts.find("ω₁ RMS 0.0125 deg/s"), std::string::npos) << texts;
  EXPECT_NE(texts.find("ω₂ RMS 0.05 deg/s"), std::string::npos) << texts;
  EXPECT_NE(texts.find("ω₃ RMS 0.25 deg/s"), std::string::npos) << texts;
  EXPECT_NE(texts.find("Gyro − bias (dots) vs reconstructed ω (lines)"), std::string::npos) << texts;

  // With "rms_deg_s" the legend shows report.json's numbers.
  add_to_report(dir_, {{"gyro_check",
                        {{"file", "gyro-input.csv"},
                         {"N", t_min.size()},
                         {"rms_deg_s", {0.111, 0.222, 0.333}},
                         {"bias_deg_s", {0.0, 0.0, 0.0}}}}});
  const DrawnTexts t = draw_and_read_texts(dir_);
  EXPECT_TRUE(t.has("ω₁ RMS 0.111 deg/s")) << t.fit;
  EXPECT_TRUE(t.has("ω₃ RMS 0.333 deg/s")) << t.fit;
  // No gyro-check.csv: the figure is still drawn, without the panel.
  fs::remove(dir_ / "gyro-check.csv");
  const DrawnTexts none = draw_and_read_texts(dir_);
  EXPECT_FALSE(none.has("RMS")) << none.fit;
}

// ----------------------------------------------------------------------------- decimation

// The reference: per (run, pixel column) group of finite samples, its first and last index and
// its smallest and largest value, computed by brute force with the definitions of
// python/magrec_plot.py (a run breaks at a non-finite value and where |y[k] - y[k-1]| > jump).
struct Group {
  std::size_t first, last;
  double lo, hi;
};

std::vector<long> runs_of(const std::vector<double>& y, double jump) {
  std::vector<long> run(y.size());
  long r = 0;
  for (std::size_t k = 0; k < y.size(); ++k) {
    if (k > 0) {
      const bool prev_finite = std::isfinite(y[k - 1]);
      if (!prev_finite || (jump > 0 && std::isfinite(y[k]) && std::abs(y[k] - y[k - 1]) > jump)) ++r;
    }
    run[k] = std::isfinite(y[k]) ? r : -1;
  }
  return run;
}

long column_of(double x, double lo, double hi, long columns) {
  if (hi <= lo) return 0;
  const double c = std::floor((x - lo) * (static_cast<double>(columns) / (hi - lo)));
  return std::clamp(static_cast<long>(c), 0L, columns - 1);
}

std::map<std::pair<long, long>, Group> brute_force_groups(const std::vector<double>& x, const std::vector<double>& y,
                                                          double lo, double hi, long columns, double jump) {
  std::map<std::pair<long, long>, Group> groups;
  const std::vector<long> run = runs_of(y, jump);
  for (std::size_t k = 0; k < y.size(); ++k) {
    if (run[k] < 0) continue;
    const auto key = std::make_pair(run[k], column_of(x[k], lo, hi, columns));
    auto it = groups.find(key);
    if (it == groups.end()) {
      groups.emplace(key, Group{k, k, y[k], y[k]});
    } else {
      it->second.last = k;
      it->second.lo = std::min(it->second.lo, y[k]);
      it->second.hi = std::max(it->second.hi, y[k]);
    }
  }
  return groups;
}

// Checks that `kept` (indices) hold, in every group, its first and last sample and samples with
// its exact min and max, at most 4 per group, all finite, ascending.
void expect_envelope_kept(const std::vector<double>& x, const std::vector<double>& y, double lo, double hi,
                          long columns, double jump, const std::vector<std::size_t>& kept, const std::string& what) {
  const auto groups = brute_force_groups(x, y, lo, hi, columns, jump);
  const std::vector<long> run = runs_of(y, jump);
  std::map<std::pair<long, long>, std::vector<std::size_t>> kept_by_group;
  for (std::size_t j = 0; j < kept.size(); ++j) {
    ASSERT_LT(kept[j], y.size()) << what;
    if (j > 0) {
      ASSERT_LT(kept[j - 1], kept[j]) << what << ": not ascending";
    }
    ASSERT_GE(run[kept[j]], 0) << what << ": a non-finite sample kept";
    kept_by_group[{run[kept[j]], column_of(x[kept[j]], lo, hi, columns)}].push_back(kept[j]);
  }
  ASSERT_EQ(kept_by_group.size(), groups.size()) << what << ": a group lost or invented";
  for (const auto& [key, g] : groups) {
    const auto& k = kept_by_group[key];
    ASSERT_FALSE(k.empty()) << what;
    EXPECT_LE(k.size(), 4u) << what;
    EXPECT_EQ(k.front(), g.first) << what << " run " << key.first << " column " << key.second;
    EXPECT_EQ(k.back(), g.last) << what << " run " << key.first << " column " << key.second;
    double lo_kept = y[k.front()], hi_kept = y[k.front()];
    for (std::size_t i : k) {
      lo_kept = std::min(lo_kept, y[i]);
      hi_kept = std::max(hi_kept, y[i]);
    }
    EXPECT_EQ(lo_kept, g.lo) << what << " run " << key.first << " column " << key.second;
    EXPECT_EQ(hi_kept, g.hi) << what << " run " << key.first << " column " << key.second;
  }
}

TEST(PlotDecimation, KeepsFirstLastMinAndMaxOfEveryPixelColumnExactly) {
  if (!matplotlib_available()) GTEST_SKIP() << "/usr/bin/python3 cannot import matplotlib";  // the script needs numpy
  const fs::path dir = fresh_directory();
  std::mt19937_64 rng(20261214);
  std::normal_distribution<double> noise(0.0, 1.0);
  struct Case {
    std::string name;
    std::size_t n;
    long columns;
    double jump;  // <= 0: none
  };
  const std::vector<Case> cases = {{"noise with NaNs and ties", 20000, 97, 0.0},
                                   {"wrapping angle", 20000, 61, 180.0},
                                   {"fewer samples than columns", 40, 300, 0.0},
                                   {"one column", 1000, 1, 0.0},
                                   {"single sample", 1, 10, 0.0}};
  for (const Case& c : cases) {
    std::vector<double> x(c.n), y(c.n);
    double t = 0.0;
    for (std::size_t k = 0; k < c.n; ++k) {
      t += 0.5 + std::abs(noise(rng));  // irregular sampling
      x[k] = t;
      if (c.jump > 0) {
        y[k] = std::remainder(7.3 * static_cast<double>(k), 360.0);  // wraps through ±180
      } else {
        y[k] = std::round(noise(rng) * 4.0) / 4.0;  // many exact ties
        if (k % 997 == 5) y[k] = std::nan("");
        if (k % 1500 == 7) y[k] = 1e6;  // spikes
      }
    }
    const double lo = x.front(), hi = x.back();
    nlohmann::json spec = {{"x", x}, {"x_range", {lo, hi}}, {"columns", c.columns}};
    spec["y"] = nlohmann::json::array();
    for (double v : y) spec["y"].push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json());
    spec["jump"] = c.jump > 0 ? nlohmann::json(c.jump) : nlohmann::json();
    write_text(dir / "in.json", spec.dump());
    std::string out;
    ASSERT_EQ(
        run_script(dir,
                   fmt::format("--decimate-json '{}' '{}'", (dir / "in.json").string(), (dir / "out.json").string()),
                   &out),
        0)
        << out;
    const auto kept = read_json(dir / "out.json")["indices"].get<std::vector<std::size_t>>();
    expect_envelope_kept(x, y, lo, hi, c.columns, c.jump, kept, c.name);
    if (c.n > static_cast<std::size_t>(40 * c.columns)) {
      EXPECT_LT(kept.size(), c.n / 5) << c.name;
    }
  }
  fs::remove_all(dir);
}

// A session long enough to be decimated (5000 rows, > 4 samples per pixel column of every axes):
// every point drawn is a sample of motion.csv exactly, and each pixel column of each curve keeps
// the full curve's min and max (the same brute force as above, on the figure's own columns).
TEST_F(PlotTest, DecimatedFigureIsExactAtTheSamplesShown) {
  constexpr int kLong = 5000;
  std::string csv =
      "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,res1,res2,res3\n";
  std::vector<double> t_s(kLong), psi(kLong), res2(kLong), model1(kLong);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 150.0);
  for (int k = 0; k < kLong; ++k) {
    const double t = 0.5 * k;  // 0.5 s steps from 05:06:07.250
    const long total_ms = 7250 + 500L * k;
    const std::string time = fmt::format("2020-03-04T{:02d}:{:02d}:{:02d}.{:03d}Z", 5 + (6 + total_ms / 60000) / 60,
                                         (6 + total_ms / 60000) % 60, (total_ms % 60000) / 1000, total_ms % 1000);
    const std::size_t u = static_cast<std::size_t>(k);
    t_s[u] = t;
    psi[u] = std::remainder(3.0 * t, 360.0);
    res2[u] = noise(rng);
    model1[u] = 20000.0 * std::sin(0.003 * t) + kBias_nT[0];
    csv += fmt::format(
        "{},1,0,0,0,{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},"
        "{:.17g},{:.17g},{:.17g}\n",
        time, std::sin(0.01 * t), std::cos(0.01 * t), 0.1, psi[u], 60.0 + 10.0 * std::sin(0.02 * t),
        std::remainder(-2.0 * t, 360.0), 90.0 + 80.0 * std::cos(0.005 * t), model1[u],
        15000.0 * std::cos(0.002 * t) + kBias_nT[1], 9000.0 + kBias_nT[2], noise(rng), res2[u], noise(rng));
  }
  write_text(dir_ / "motion.csv", csv);
  add_to_report(dir_, {{"N", kLong}});
  const fs::path dump = dir_ / "series.json";
  std::string out;
  ASSERT_EQ(run_script(dir_, fmt::format("'{}' --dump-series '{}'", dir_.string(), dump.string()), &out), 0) << out;
  const nlohmann::json s = read_json(dump);
  const std::vector<double> t_min = s["t_min"].get<std::vector<double>>();
  ASSERT_EQ(t_min.size(), static_cast<std::size_t>(kLong));
  const auto check = [&](const std::string& name, const std::vector<double>& y, double jump) {
    const nlohmann::json& d = s["displayed"][name];
    ASSERT_TRUE(d.is_object()) << name;
    EXPECT_TRUE(d["decimated"].get<bool>()) << name;
    const long columns = d["columns"].get<long>();
    const double lo = d["x_range"][0].get<double>(), hi = d["x_range"][1].get<double>();
    EXPECT_EQ(lo, t_min.front());
    EXPECT_EQ(hi, t_min.back());
    // Map each displayed point back to its sample (x strictly increasing), NaNs are the breaks.
    std::vector<std::size_t> kept;
    for (std::size_t j = 0; j < d["x"].size(); ++j) {
      if (d["y"][j].is_null()) continue;
      const double xj = d["x"][j].get<double>(), yj = d["y"][j].get<double>();
      const auto it = std::lower_bound(t_min.begin(), t_min.end(), xj);
      ASSERT_TRUE(it != t_min.end() && *it == xj) << name << ": a displayed x that is no sample time";
      const std::size_t k = static_cast<std::size_t>(it - t_min.begin());
      ASSERT_EQ(yj, y[k]) << name << ": displayed value is not the sample's";
      kept.push_back(k);
    }
    EXPECT_LT(kept.size(), static_cast<std::size_t>(kLong)) << name;
    expect_envelope_kept(t_min, y, lo, hi, columns, jump, kept, name);
  };
  check("psi_deg", psi, 180.0);
  check("residual2_nT", res2, 0.0);
  std::vector<double> model1_minus_bias(model1);
  for (double& v : model1_minus_bias) v -= kBias_nT[0];
  check("model1_minus_bias_nT", model1_minus_bias, 0.0);
}

// Both readers of motion.csv (vectorised, and row by row for files with comments) give the same
// numbers, bit for bit.
TEST_F(PlotTest, BothCsvReadersGiveTheSameSeries) {
  const fs::path fast = dir_ / "fast.json", slow = dir_ / "slow.json";
  std::string out;
  ASSERT_EQ(run_script(dir_, fmt::format("'{}' --dump-series '{}'", dir_.string(), fast.string()), &out), 0) << out;
  std::string csv = slurp(dir_ / "motion.csv");
  csv.insert(csv.find('\n') + 1, "# a comment line sends the reader down the row-by-row path\n");
  write_text(dir_ / "motion.csv", csv);
  ASSERT_EQ(run_script(dir_, fmt::format("'{}' --dump-series '{}'", dir_.string(), slow.string()), &out), 0) << out;
  const nlohmann::json a = read_json(fast), b = read_json(slow);
  for (const char* key : {"t_min", "psi_deg", "delta_deg", "omega_deg_s", "measured_minus_bias_nT", "residual_nT"})
    EXPECT_EQ(a[key], b[key]) << key;
}

// 200 000 rows (0.1 s over 5.6 h): the figures are drawn (the time is measured by
// scripts/bench-figures.py, not asserted here).
TEST_F(PlotTest, TwoHundredThousandRowsAreDrawn) {
  constexpr int kBig = 200000;
  std::string csv =
      "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,res1,res2,res3\n";
  csv.reserve(static_cast<std::size_t>(kBig) * 120);
  for (int k = 0; k < kBig; ++k) {
    const double t = 0.1 * k;
    const long ms = 7000 + 100L * k;  // from 05:06:00.000
    const long seconds = ms / 1000, minutes = 6 + seconds / 60;
    csv += fmt::format(
        "2020-03-04T{:02d}:{:02d}:{:02d}.{:03d}Z,1,0,0,0,{:.6f},{:.6f},{:.6f},{:.4f},{:.4f},{:.4f},{:.4f},"
        "{:.2f},{:.2f},{:.2f},{:.2f},{:.2f},{:.2f}\n",
        5 + minutes / 60, minutes % 60, seconds % 60, ms % 1000, std::sin(1e-3 * t), std::cos(1e-3 * t), 0.5,
        std::remainder(30.0 * t, 360.0), 60.0 + 10.0 * std::sin(0.01 * t), std::remainder(-20.0 * t, 360.0),
        90.0 + 45.0 * std::cos(0.001 * t), 20000.0 * std::sin(0.002 * t), 15000.0 * std::cos(0.002 * t), 9000.0,
        300.0 * std::sin(1.7 * k), 300.0 * std::sin(2.9 * k), 300.0 * std::sin(0.37 * k));
  }
  write_text(dir_ / "motion.csv", csv);
  add_to_report(dir_, {{"N", kBig}, {"t1", "2020-03-04T05:06:07.000Z"}, {"diagnostics", kSuspectDiagnostics}});
  const DrawnTexts t = draw_and_read_texts(dir_);
  EXPECT_TRUE(t.has("N = 200000")) << t.fit;
  EXPECT_TRUE(t.has("duration 333.3 min")) << t.fit;  // 199 999 × 0.1 s
  const auto fit = png_size(dir_ / "fit.png");
  EXPECT_EQ(fit[0], 1920u);
  EXPECT_EQ(fit[1], 1200u);
  EXPECT_EQ(slurp(dir_ / "fit.pdf").substr(0, 5), "%PDF-");
  EXPECT_LT(fs::file_size(dir_ / "fit.pdf"), 3u * 1024 * 1024);  // decimated: not 200 000 points a curve
}

}  // namespace
}  // namespace magrec
