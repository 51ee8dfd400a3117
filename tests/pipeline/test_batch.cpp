// magrec batch (pipeline/batch.hpp, io/batch_manifest.hpp, apps/magrec/cmd_batch.cpp): manifests
// in both forms, every session fitted as `magrec fit` fits it (byte-identical report.json), the
// same summary for any number of threads, resumption, failures recorded without stopping the
// others, an interrupted batch, --chain, each session's figures, and the command's exit codes.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/cli_runner.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/batch_manifest.hpp"
#include "magrec/io/plot_runner.hpp"
#include "magrec/pipeline/batch.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;
const std::string kExample = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16/session";

// One [[session]] of the bundled example's window [from, to], from its truth when `truth` is set.
std::string example_session_toml(const char* id, const char* from, const char* to, bool truth,
                                 const std::string& csv = "") {
  return std::string("[[session]]\nid = \"") + id + "\"\nmeasurements = \"" +
         (csv.empty() ? kExample + "/measurements.csv" : csv) + "\"\ntle = \"" + kExample + "/satellite.tle\"\n" +
         "from = " + from + "\nto = " + to + "\n" + (truth ? "initial = \"" + kExample + "/truth.json\"\n" : "");
}

// Three windows of the bundled example: two started from the truth (fast), one searched.
std::string example_manifest_toml(const std::string& broken_measurements = "") {
  std::string m = example_session_toml("a", "2013-05-16T20:25:00Z", "2013-05-16T20:45:00Z", true) +
                  example_session_toml("b", "2013-05-16T21:00:00Z", "2013-05-16T21:20:00Z", false) +
                  example_session_toml("c", "2013-05-16T21:40:00Z", "2013-05-16T22:00:00Z", true);
  if (!broken_measurements.empty())
    m += example_session_toml("d", "2013-05-16T22:00:00Z", "2013-05-16T22:20:00Z", true, broken_measurements);
  return m;
}

class Batch : public test::CliTest {
 protected:
  BatchManifest manifest(const std::string& text) {
    write("manifest.toml", text);
    return read_batch_manifest(path("manifest.toml").string());
  }
  BatchOptions options(const std::string& out, int threads = 2) {
    BatchOptions o;
    o.out_dir = path(out).string();
    o.threads = threads;
    o.figures = false;
    return o;
  }
};

// Drops the wall_s column (the only one that depends on the machine).
std::string without_wall_times(const std::string& csv) {
  std::string out, line;
  std::istringstream in(csv);
  while (std::getline(in, line)) {
    // wall_s is the second-to-last column; the last (error) is quoted and may hold commas.
    const std::size_t error_start = line.rfind(",\"");
    if (error_start == std::string::npos) {  // the header
      out += line + "\n";
      continue;
    }
    const std::size_t wall_start = line.rfind(',', error_start - 1);
    out += line.substr(0, wall_start) + line.substr(error_start) + "\n";
  }
  return out;
}

TEST_F(Batch, ManifestFormsAgreeAndBadEntriesAreRefused) {
  write("m.csv",
        "# sessions of the example\nid,measurements,tle,from,to,initial,seed\n"
        "a,s/measurements.csv,s/satellite.tle,2013-05-16T20:25:00Z,,s/truth.json,7\n"
        "b,s/measurements.csv,s/satellite.tle,,,,\n");
  write("m.toml",
        "[[session]]\nid = \"a\"\nmeasurements = \"s/measurements.csv\"\ntle = \"s/satellite.tle\"\n"
        "from = 2013-05-16T20:25:00Z\ninitial = \"s/truth.json\"\nseed = 7\n"
        "[[session]]\nid = \"b\"\nmeasurements = \"s/measurements.csv\"\ntle = \"s/satellite.tle\"\n");
  const BatchManifest csv = read_batch_manifest(path("m.csv").string());
  const BatchManifest toml = read_batch_manifest(path("m.toml").string());
  ASSERT_EQ(csv.sessions.size(), 2u);
  ASSERT_EQ(toml.sessions.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(csv.sessions[k].id, toml.sessions[k].id);
    EXPECT_EQ(csv.sessions[k].measurements_path, toml.sessions[k].measurements_path);
    EXPECT_EQ(csv.sessions[k].measurements_path, (dir_ / "s/measurements.csv").string());  // relative to the manifest
    EXPECT_EQ(csv.sessions[k].initial_path, toml.sessions[k].initial_path);
    EXPECT_EQ(csv.sessions[k].seed, toml.sessions[k].seed);
    EXPECT_EQ(csv.sessions[k].from.has_value(), toml.sessions[k].from.has_value());
  }
  EXPECT_EQ(*csv.sessions[0].seed, 7u);
  EXPECT_FALSE(csv.sessions[1].seed.has_value());

  const auto error_of = [&](const std::string& name, const std::string& text) {
    write(name, text);
    try {
      read_batch_manifest(path(name).string());
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const auto expect_error = [&](const std::string& name, const std::string& text, const std::string& needle) {
    const std::string e = error_of(name, text);
    EXPECT_NE(e.find(needle), std::string::npos) << name << ": " << e;
  };
  const std::string s = "measurements = \"x.csv\"\ntle = \"x.tle\"\n";
  expect_error("dup.toml", "[[session]]\nid = \"a\"\n" + s + "[[session]]\nid = \"a\"\n" + s,
               "dup.toml:5: id: 'a' names two sessions");
  expect_error("slash.toml", "[[session]]\nid = \"a/x\"\n" + s, "may hold only letters");
  expect_error("dot.toml", "[[session]]\nid = \".x\"\n" + s, "must not start with a dot");
  expect_error("key.toml", "[[session]]\nid = \"a\"\nmeasurment = \"x\"\n" + s, "session.measurment: unknown key");
  expect_error("tle.toml", "[[session]]\nid = \"a\"\nmeasurements = \"x.csv\"\n", "tle: is required");
  expect_error("none.toml", "config = \"f.toml\"\n", "lists no session");
  expect_error("order.toml",
               "[[session]]\nid = \"a\"\n" + s + "from = 2020-01-02T00:00:00Z\nto = 2020-01-01T00:00:00Z\n",
               "to: must be after from");
  expect_error("col.csv", "id,measurements,tle,colour\na,x,y,red\n", "col.csv:1: colour: unknown column");
  expect_error("cells.csv", "id,measurements,tle\na,x,y,z\n", "cells.csv:2: 4 cells");
  expect_error("seed.csv", "id,measurements,tle,seed\na,x,y,-3\n",
               "seed.csv:2: seed: '-3' is not a non-negative integer");
  expect_error("req.csv", "id,tle\na,y\n", "measurements");
}

// Each session's report.json is the one `magrec fit` writes for the same session and options.
TEST_F(Batch, SessionsAreFittedAsMagrecFitFitsThem) {
  const BatchManifest m = manifest(example_manifest_toml());
  const std::vector<BatchSessionResult> results = run_batch(m, options("out"));
  ASSERT_EQ(results.size(), 3u);
  for (const BatchSessionResult& r : results) EXPECT_EQ(r.exit_code, 0) << r.id << ": " << r.error;
  EXPECT_EQ(results[1].start, "global search");
  // Session b through the CLI.
  const auto cli =
      run("fit --no-plot --quiet --threads 1 --tle " + kExample + "/satellite.tle --measurements " + kExample +
          "/measurements.csv --from 2013-05-16T21:00:00Z --to 2013-05-16T21:20:00Z --out " + path("fit-b").string());
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_EQ(test::slurp(path("out/b/report.json")), test::slurp(path("fit-b/report.json")));
  EXPECT_EQ(test::slurp(path("out/b/motion.csv")), test::slurp(path("fit-b/motion.csv")));
  // And the summary has b's numbers.
  const nlohmann::json report = nlohmann::json::parse(test::slurp(path("fit-b/report.json")));
  const std::string csv = format_sessions_csv(results);
  EXPECT_NE(csv.find(fmt::format("b,{},", report["t1"].get<std::string>())), std::string::npos) << csv;
  EXPECT_NE(csv.find(fmt::format(",{:.10g},", report["parameters"]["lambda"]["value"].get<double>())),
            std::string::npos)
      << csv;
  // Nothing half-made is left.
  for (const auto& entry : fs::directory_iterator(path("out")))
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
}

TEST_F(Batch, ThreadsDoNotChangeTheResultsAndAFailureStopsNothing) {
  const BatchManifest m = manifest(example_manifest_toml("/nonexistent/measurements.csv"));
  const std::vector<BatchSessionResult> one = run_batch(m, options("one", 1));
  const std::vector<BatchSessionResult> two = run_batch(m, options("two", 2));
  ASSERT_EQ(one.size(), 4u);
  EXPECT_EQ(one[3].exit_code, 2);
  EXPECT_NE(one[3].error.find("/nonexistent/measurements.csv: cannot open the measurements file"), std::string::npos)
      << one[3].error;
  EXPECT_TRUE(fs::is_regular_file(path("one/d/status.json")));
  for (int k = 0; k < 3; ++k) EXPECT_EQ(one[k].exit_code, 0) << one[k].id;
  EXPECT_EQ(without_wall_times(format_sessions_csv(one)), without_wall_times(format_sessions_csv(two)));
  for (const char* id : {"a", "b", "c"})
    EXPECT_EQ(test::slurp(path(std::string("one/") + id + "/report.json")),
              test::slurp(path(std::string("two/") + id + "/report.json")));
}

// Each session's figures are drawn into its directory, two sessions at a time, and they are the
// figures a fresh run of the script draws from the published result.
TEST_F(Batch, EachSessionsFiguresAreDrawnBesideItsResult) {
  if (!matplotlib_available()) GTEST_SKIP() << "/usr/bin/python3 cannot import matplotlib";
  const std::string two_windows = example_session_toml("a", "2013-05-16T20:25:00Z", "2013-05-16T20:45:00Z", true) +
                                  example_session_toml("c", "2013-05-16T21:40:00Z", "2013-05-16T22:00:00Z", true);
  BatchOptions o = options("out", 2);
  o.figures = true;
  const std::vector<BatchSessionResult> results = run_batch(manifest(two_windows), o);
  ASSERT_EQ(results.size(), 2u);
  for (const BatchSessionResult& r : results) {
    EXPECT_EQ(r.exit_code, 0) << r.id << ": " << r.error;
    EXPECT_EQ(r.error, "") << r.id;
    const fs::path dir = path("out/" + r.id);
    EXPECT_EQ(test::slurp(dir / "fit.png").substr(1, 3), "PNG") << r.id;
    EXPECT_EQ(test::slurp(dir / "fit.pdf").substr(0, 5), "%PDF-") << r.id;
    const PlotRun fresh = run_plot_script(dir.string(), path("fresh-" + r.id + "-").string());
    ASSERT_TRUE(fresh.ok) << fresh.message;
    EXPECT_EQ(test::slurp(dir / "fit.png"), test::slurp(path("fresh-" + r.id + "-fit.png"))) << r.id;
    EXPECT_EQ(test::slurp(dir / "correlation.png"), test::slurp(path("fresh-" + r.id + "-correlation.png"))) << r.id;
  }
}

TEST_F(Batch, ARerunKeepsCompleteSessionsAndRedoesChangedAndFailedOnes) {
  write("copy.csv", test::slurp(kExample + "/measurements.csv"));
  const BatchManifest m = manifest(example_manifest_toml(path("copy.csv").string()));
  const std::vector<BatchSessionResult> first = run_batch(m, options("out"));
  for (const BatchSessionResult& r : first) EXPECT_FALSE(r.resumed);
  const auto written = fs::last_write_time(path("out/a/report.json"));
  // Session d's input changes (one more comment-free copy of a row's digits), a's status is lost.
  std::string changed = test::slurp(path("copy.csv"));
  changed.replace(changed.find("-39681.101"), 10, "-39681.102");
  write("copy.csv", changed);
  fs::remove(path("out/c/status.json"));
  const std::vector<BatchSessionResult> second = run_batch(m, options("out"));
  EXPECT_TRUE(second[0].resumed);
  EXPECT_TRUE(second[1].resumed);
  EXPECT_FALSE(second[2].resumed);  // no status: redone
  EXPECT_FALSE(second[3].resumed);  // input changed: redone
  EXPECT_EQ(fs::last_write_time(path("out/a/report.json")), written);
  EXPECT_EQ(second[0].report, first[0].report);
}

TEST_F(Batch, AStopRequestLeavesTheRestNotRun) {
  const BatchManifest m = manifest(example_manifest_toml());
  BatchOptions o = options("out", 1);
  int started = 0;
  o.stop_requested = [&] { return ++started > 1; };  // one session, then Ctrl-C
  const std::vector<BatchSessionResult> r = run_batch(m, o);
  int done = 0, not_run = 0;
  for (const BatchSessionResult& s : r) {
    if (s.exit_code == 0) ++done;
    if (s.error == "not run: the batch was interrupted") ++not_run;
  }
  EXPECT_EQ(done, 1);
  EXPECT_EQ(not_run, 2);
}

TEST_F(Batch, ChainStartsFromThePreviousGoodSession) {
  std::string text = example_manifest_toml();
  // Without initial files: a is searched, b and c chained.
  for (std::size_t at; (at = text.find("initial = ")) != std::string::npos;)
    text.erase(at, text.find('\n', at) - at + 1);
  const BatchManifest m = manifest(text);
  BatchOptions o = options("chain");
  o.chain = true;
  o.chain_max_gap_s = 3600.0;
  const std::vector<BatchSessionResult> chained = run_batch(m, o);
  EXPECT_EQ(chained[0].start, "global search");
  EXPECT_EQ(chained[1].start.rfind("chained from a (gap 9", 0), 0u) << chained[1].start;
  EXPECT_EQ(chained[2].start.rfind("chained from b", 0), 0u) << chained[2].start;
  // The same minimum as the search finds alone (b searched in the plain batch).
  const std::vector<BatchSessionResult> plain = run_batch(m, options("plain"));
  for (int k = 1; k < 3; ++k) {
    ASSERT_EQ(chained[k].exit_code, 0) << chained[k].error;
    for (const char* p : {"lambda", "mu", "gamma", "alpha", "beta"}) {
      const double a = chained[k].report["parameters"][p]["value"].get<double>();
      const double b = plain[k].report["parameters"][p]["value"].get<double>();
      const double sigma = plain[k].report["parameters"][p]["sigma"].get<double>();
      EXPECT_LT(std::abs(a - b), 0.01 * sigma) << chained[k].id << " " << p;
    }
  }
  // A gap beyond the limit is not bridged.
  o.out_dir = path("short").string();
  o.chain_max_gap_s = 60.0;
  const std::vector<BatchSessionResult> unchained = run_batch(m, o);
  EXPECT_EQ(unchained[1].start, "global search");
}

TEST_F(Batch, CommandWritesTheSummaryAndExitsByTheWorstSession) {
  write("manifest.toml", example_manifest_toml());
  auto r = run("batch " + path("manifest.toml").string() + " --no-plot --out " + path("out").string());
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("3 of 3 sessions good"), std::string::npos) << r.out;
  const std::string csv = test::slurp(path("out/sessions.csv"));
  EXPECT_EQ(csv.rfind("id,t1,span_s,N,lambda,lambda_sigma,mu,mu_sigma,gamma_rad,gamma_sigma_rad,", 0), 0u) << csv;
  // trends.png from that summary (the script `magrec batch` runs without --no-plot).
  const std::string script = std::string(MAGREC_SOURCE_DATA_DIR) + "/../python/magrec_plot.py";
  const std::string png = path("trends.png").string();
  ASSERT_EQ(std::system(("/usr/bin/python3 " + script + " --trends " + path("out/sessions.csv").string() + " " + png +
                         " >/dev/null 2>&1")
                            .c_str()),
            0);
  EXPECT_EQ(test::slurp(png).substr(1, 3), "PNG");
  write("empty.csv", "id,t1\n");
  EXPECT_EQ(WEXITSTATUS(std::system(("/usr/bin/python3 " + script + " --trends " + path("empty.csv").string() + " " +
                                     png + " >/dev/null 2>&1")
                                        .c_str())),
            2);  // no session with a result: bad input
  // A rerun keeps everything.
  r = run("batch " + path("manifest.toml").string() + " --no-plot --out " + path("out").string());
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n') >= 4, true);
  EXPECT_NE(r.out.find("kept from an earlier run"), std::string::npos) << r.out;
  // A session that cannot be read: exit 4, the others still done.
  write("bad.toml", example_manifest_toml("/nonexistent/m.csv"));
  r = run("batch " + path("bad.toml").string() + " --no-plot --out " + path("bad").string());
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find("1 of 4 sessions are not good"), std::string::npos) << r.err;
  // A bad manifest: exit 2, nothing written.
  write("worse.toml", "[[session]]\nid = \"a\"\n");
  r = run("batch " + path("worse.toml").string() + " --out " + path("worse").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("worse.toml:1: measurements: is required"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("worse")));
}

}  // namespace
}  // namespace magrec

namespace magrec {
namespace {

// `magrec batch --joint` on the bundled simulated mission: the shared parameters within 3σ of the
// simulation's truth (truth.json), σ below every session's own, and the session list complete.
TEST_F(Batch, JointFitOfTheExampleMissionRecoversTheTruth) {
  const std::string mission = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/mission";
  const auto r = run("batch " + mission + "/manifest.toml --no-plot --out " + path("out").string() +
                     " --joint lambda,mu,gamma,alpha,beta");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const nlohmann::json joint = nlohmann::json::parse(test::slurp(path("out/joint.json")));
  const nlohmann::json truth = nlohmann::json::parse(test::slurp(mission + "/s01/truth.json"));
  ASSERT_EQ(joint["sessions"].size(), 5u);
  EXPECT_TRUE(joint["converged"].get<bool>());
  for (const char* p : {"lambda", "mu", "gamma", "alpha", "beta"}) {
    const double value = joint["shared"][p]["value"].get<double>();
    const double sigma = joint["shared"][p]["sigma"].get<double>();
    EXPECT_LT(std::abs(value - truth["parameters"][p]["value"].get<double>()), 3.0 * sigma) << p;
    for (const char* id : {"s01", "s02", "s03", "s04", "s05"}) {
      const nlohmann::json own = nlohmann::json::parse(test::slurp(path(std::string("out/") + id + "/report.json")));
      EXPECT_LT(sigma, own["parameters"][p]["sigma"].get<double>()) << p << " " << id;
    }
  }
  EXPECT_EQ(joint["parameter_order"][0], "lambda");
  EXPECT_EQ(joint["covariance"].size(), joint["parameter_order"].size());
  // A name that cannot be shared is bad input before any work.
  const auto bad =
      run("batch " + mission + "/manifest.toml --no-plot --out " + path("bad").string() + " --joint omega1");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_FALSE(fs::exists(path("bad")));
}

// A mission whose magnetometer multiplies the field by one symmetric S (simulated with
// [sensor] calibration): `--joint ...,calibration` shares S over the sessions, and joint.json's S
// is within 3σ of the simulation's, with σ below each session's own fit's. Each session starts
// from its truth (the global search is tested elsewhere); sessions fitted without a calibration
// cannot share one (bad input).
TEST_F(Batch, JointFitSharesTheMagnetometerCalibration) {
  const std::string mission = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/mission";
  std::string case_toml = test::slurp(mission + "/case.toml");
  case_toml.replace(case_toml.find("satellite-synthetic.tle"), 23, mission + "/satellite-synthetic.tle");
  case_toml += "\n[sensor]\ncalibration = [[1.015, 0.006, -0.004], [0.006, 0.99, 0.005], [-0.004, 0.005, 1.008]]\n";
  write("case.toml", case_toml);
  const auto simulated =
      run("simulate --mission " + path("case.toml").string() + " --sessions 3 --out " + path("m").string());
  ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
  std::string manifest = test::slurp(path("m/manifest.toml"));
  for (const char* id : {"s01", "s02", "s03"}) {
    const std::string key = std::string("id = \"") + id + "\"";
    manifest.replace(manifest.find(key), key.size(), key + "\ninitial = \"" + id + "/truth.json\"");
  }
  write("m/fit.toml", "[fit]\ncalibration = \"symmetric\"\n");
  write("m/calibrated.toml", "config = \"fit.toml\"\n" + manifest);
  const auto r = run("batch " + path("m/calibrated.toml").string() + " --no-plot --out " + path("out").string() +
                     " --joint lambda,mu,gamma,alpha,beta,calibration");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const nlohmann::json joint = nlohmann::json::parse(test::slurp(path("out/joint.json")));
  EXPECT_TRUE(joint["converged"].get<bool>());
  const nlohmann::json& s = joint["shared_calibration"];
  ASSERT_EQ(s["mode"], "symmetric");
  const double truth[3][3] = {{1.015, 0.006, -0.004}, {0.006, 0.99, 0.005}, {-0.004, 0.005, 1.008}};
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      const std::string name = "S" + std::to_string(i + 1) + std::to_string(j + 1);
      const double value = s[name]["value"].get<double>(), sigma = s[name]["sigma"].get<double>();
      EXPECT_LT(std::abs(value - truth[i][j]), 3.0 * sigma) << name << " " << value << " +- " << sigma;
      for (const char* id : {"s01", "s02", "s03"}) {
        const nlohmann::json own = nlohmann::json::parse(test::slurp(path(std::string("out/") + id + "/report.json")));
        EXPECT_LT(sigma, own["calibration"]["matrix_sigma"][i][j].get<double>()) << name << " " << id;
      }
    }
  }
  write("m/none.toml", "[fit]\ncalibration = \"none\"\n");
  write("m/uncalibrated.toml", "config = \"none.toml\"\n" + manifest);
  const auto uncalibrated = run("batch " + path("m/uncalibrated.toml").string() + " --no-plot --out " +
                                path("plain").string() + " --joint lambda,calibration");
  EXPECT_EQ(uncalibrated.exit_code, 2) << uncalibrated.err;
  EXPECT_NE(uncalibrated.err.find("calibration cannot be shared"), std::string::npos) << uncalibrated.err;
}

// Sessions of two bodies (λ 1.226 and 1.30, the example mission's case otherwise) fitted jointly
// as if they were one satellite: the joint fit converges, but the consistency test against the
// sessions' own fits makes it suspect: exit 4, joint.json "verdict": "suspect" with its reason,
// and the restarts from the sessions' own values are reported. Each session starts from its truth.
TEST_F(Batch, JointFitOfSessionsThatDisagreeIsSuspect) {
  const std::string mission = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/mission";
  std::string manifest;
  for (const char* body : {"a", "b"}) {
    std::string case_toml = test::slurp(mission + "/case.toml");
    case_toml.replace(case_toml.find("satellite-synthetic.tle"), 23, mission + "/satellite-synthetic.tle");
    if (std::string(body) == "b") case_toml.replace(case_toml.find("lambda = 1.226"), 14, "lambda = 1.300");
    write(std::string(body) + ".toml", case_toml);
    const auto simulated = run("simulate --mission " + path(std::string(body) + ".toml").string() +
                               " --sessions 2 --out " + path(body).string());
    ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
    for (const char* id : {"s01", "s02"}) {
      const std::string dir = path(body).string() + "/" + id;
      manifest += "[[session]]\nid = \"" + std::string(body) + id + "\"\nmeasurements = \"" + dir +
                  "/measurements.csv\"\ntle = \"" + dir + "/satellite.tle\"\ninitial = \"" + dir + "/truth.json\"\n";
    }
  }
  write("two.toml", manifest);
  const auto r = run("batch " + path("two.toml").string() + " --no-plot --out " + path("out").string() +
                     " --joint lambda,mu,gamma,alpha,beta");
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  const nlohmann::json joint = nlohmann::json::parse(test::slurp(path("out/joint.json")));
  EXPECT_TRUE(joint["converged"].get<bool>());
  EXPECT_EQ(joint["verdict"], "suspect");
  EXPECT_NE(joint["reason"].get<std::string>().find("disagree"), std::string::npos) << joint["reason"];
  EXPECT_LT(joint["consistency"]["p_value"].get<double>(), 1e-3);
  EXPECT_EQ(joint["consistency"]["degrees_of_freedom"].get<double>(), 15.0);  // 5 shared x (4 - 1)
  EXPECT_NE(r.err.find("restarts from the sessions' own values"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace magrec
