// `magrec fit --step --frame GCRF --aem` as a program, at the example's truth without iterating
// (0.3 s): motion-grid.csv on the grid, the AEM in GCRF on the same grid carrying motion-grid.csv's
// B -> GCRF quaternion, and the options' refusals (exit 2). (A named namespace: the unity build
// joins this file with the other CLI tests.)
#include <cmath>
#include <sstream>
#include <vector>

#include "common/cli_runner.hpp"
#include "magrec/io/aem.hpp"

using magrec::test::CliTest;

namespace fit_frames_cli {
const std::string kSession = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16/session";
const std::string kBase = "fit --tle " + kSession + "/satellite.tle --measurements " + kSession +
                          "/measurements.csv --initial " + kSession + "/truth.json --max-iterations 0 --no-plot";

std::vector<std::vector<std::string>> csv_rows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::istringstream l(line);
    std::string f;
    while (std::getline(l, f, ',')) fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}
}  // namespace fit_frames_cli

using fit_frames_cli::csv_rows;
using fit_frames_cli::kBase;

class FitFramesCli : public CliTest {};

TEST_F(FitFramesCli, StepWritesTheGridAndTheAemInGcrf) {
  const auto r =
      run(kBase + " --out " + path("out").string() + " --step 60 --frame GCRF --aem " + path("a.aem").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto grid = csv_rows(magrec::test::slurp(path("out") / "motion-grid.csv"));
  // The example spans 214.4 min from its first sample: grid 0, 60, ..., 12840 s → 215 rows.
  ASSERT_EQ(grid.size(), 1u + 215u);
  ASSERT_EQ(grid[0].size(), 20u);
  EXPECT_EQ(grid[0][12], "q_gcrf0");
  EXPECT_EQ(grid[1][0], "2013-05-16T20:25:29.000Z");
  EXPECT_EQ(grid[2][0], "2013-05-16T20:26:29.000Z");
  const magrec::AemMessage aem = magrec::read_aem(path("a.aem").string());
  ASSERT_EQ(aem.segments.size(), 1u);
  EXPECT_EQ(aem.segments[0].metadata.ref_frame_a, "GCRF");
  const magrec::AemBodyAttitude att = magrec::body_attitude(aem.segments[0]);
  ASSERT_EQ(att.time.size(), 215u);
  for (std::size_t k = 0; k < att.time.size(); k += 50) {
    const double sign = att.q_body_to_ref[k][0] * std::stod(grid[k + 1][12]) < 0 ? -1.0 : 1.0;
    for (int i = 0; i < 4; ++i)  // the CSV's 12 decimals
      EXPECT_NEAR(att.q_body_to_ref[k][i], sign * std::stod(grid[k + 1][12 + static_cast<std::size_t>(i)]), 2e-12) << k;
  }
}

TEST_F(FitFramesCli, BadStepOrFrameIsExit2) {
  EXPECT_EQ(run(kBase + " --out " + path("o").string() + " --step 0").exit_code, 2);
  EXPECT_EQ(run(kBase + " --out " + path("o").string() + " --step -5").exit_code, 2);
  EXPECT_EQ(run(kBase + " --out " + path("o").string() + " --frame ITRF").exit_code, 2);
}
