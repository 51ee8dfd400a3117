// `magrec fit` on the ingest and reporting paths of issue 16, run as a program on the short good
// session of tests/data/bad/good/: --quiet prints errors only (warnings still in report.json), a
// --no-plot run removes the figures of an earlier run, report.json lists "fixed" and
// "undetermined", and the console says "fixed" for a fixed parameter.
#include <fstream>

#include <nlohmann/json.hpp>

#include "common/cli_runner.hpp"

using magrec::test::CliTest;
namespace fs = std::filesystem;

namespace {

const std::string kGood = std::string(MAGREC_TEST_DATA_DIR) + "/bad/good";
const std::string kBad = std::string(MAGREC_TEST_DATA_DIR) + "/bad";

std::string fit_args(const std::string& csv, const fs::path& out) {
  return "fit --no-plot --max-iterations 0 --tle '" + kGood + "/satellite.tle' --measurements '" + csv +
         "' --initial '" + kGood + "/truth.json' --out '" + out.string() + "'";
}

}  // namespace

class IngestCli : public CliTest {};

TEST_F(IngestCli, QuietPrintsErrorsOnlyAndWarningsStayInTheReport) {
  // An extra column gives a warning.
  const magrec::test::CliResult loud = run(fit_args(kBad + "/csv-extra-column.csv", path("loud")));
  ASSERT_EQ(loud.exit_code, 0) << loud.err;
  EXPECT_NE(loud.err.find("warning"), std::string::npos) << loud.err;
  const magrec::test::CliResult quiet = run("--quiet " + fit_args(kBad + "/csv-extra-column.csv", path("quiet")));
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_EQ(quiet.err, "");
  EXPECT_EQ(quiet.out, "");
  std::ifstream in(path("quiet") / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  bool found = false;
  for (const auto& w : report["warnings"])
    found = found || w.get<std::string>().find("temperature_C") != std::string::npos;
  EXPECT_TRUE(found) << report["warnings"].dump();
}

TEST_F(IngestCli, NoPlotRemovesStaleFiguresAndReportListsFixed) {
  const fs::path out = path("out");
  fs::create_directories(out);
  for (const char* name : {"fit.png", "fit.pdf", "correlation.png"}) std::ofstream(out / name) << "old";
  const magrec::test::CliResult r = run(fit_args(kGood + "/short.csv", out) + " --fix lambda=1.226,mu=0.306,p");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"fit.png", "fit.pdf", "correlation.png"}) EXPECT_FALSE(fs::exists(out / name)) << name;
  std::ifstream in(out / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["fixed"], nlohmann::json({"p1", "p2", "p3", "lambda", "mu"}));
  ASSERT_TRUE(report["undetermined"].is_array());
  for (const auto& u : report["undetermined"]) {
    EXPECT_TRUE(u.contains("name") && u.contains("reason")) << u.dump();
  }
  EXPECT_TRUE(report["parameters"]["lambda"]["sigma"].is_null());
  EXPECT_NE(r.out.find("lambda"), std::string::npos);
  EXPECT_NE(r.out.find("fixed"), std::string::npos) << r.out;
}
