// The atomic writer (core/atomic_file.hpp): a file written in pieces is the pieces' concatenation,
// an abandoned writer leaves the target as it was and no temporary behind, an unwritable place is
// an InputError naming the file; and motion.csv written in 1-MB pieces (io/motion_csv.hpp) equals
// its whole-text form byte for byte.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/temp_files.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/motion_csv.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

using test::slurp;

fs::path fresh_directory() { return test::fresh_directory("magrec_atomic"); }

int files_in(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(AtomicFileWriter, PiecesAreConcatenatedAndAnAbandonedWriterChangesNothing) {
  const fs::path dir = fresh_directory();
  const fs::path target = dir / "out.txt";
  {
    AtomicFileWriter file(target.string());
    file.write("first,");
    file.write("");
    file.write(std::string(3 << 20, 'x'));
    file.write("last\n");
    EXPECT_FALSE(fs::exists(target));  // nothing there until commit
    file.commit();
    EXPECT_THROW(file.write("more"), InputError);
  }
  EXPECT_EQ(slurp(target), "first," + std::string(3 << 20, 'x') + "last\n");
  EXPECT_EQ(files_in(dir), 1);
  {
    AtomicFileWriter file(target.string());
    file.write("a replacement that is never committed");
  }
  EXPECT_EQ(slurp(target), "first," + std::string(3 << 20, 'x') + "last\n");
  EXPECT_EQ(files_in(dir), 1);  // the temporary is gone
  write_file_atomically(target.string(), "whole\n");
  EXPECT_EQ(slurp(target), "whole\n");
  try {
    AtomicFileWriter file((dir / "no-such-dir" / "x.txt").string());
    ADD_FAILURE() << "no error for a missing directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.txt"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(MotionCsv, WrittenInPiecesEqualsTheWholeText) {
  // 12 000 records (~4 MB of text, so several 1-MB pieces), with NaN δ on some rows.
  std::vector<MotionRecord> records(12000);
  for (std::size_t k = 0; k < records.size(); ++k) {
    MotionRecord& m = records[k];
    const double t = static_cast<double>(k);
    m.time = UtcInstant::from_calendar(2024, 4, 9, 12, 0, 0.0).plus_seconds(0.1 * t);
    m.q_body_to_teme = Quaternion4(std::cos(t), std::sin(t), 0.1, -0.2).normalized();
    m.q_body_to_gcrf = m.q_body_to_teme;
    m.q_body_to_lvlh = Quaternion4(1, 0, 0, 0);
    m.omega_body_rad_s = Eigen::Vector3d(0.01, -0.02, 0.03 * std::sin(t));
    m.euler313_rad = Eigen::Vector3d(t * 1e-3, 0.5, -0.25);
    m.delta_rad = k % 7 == 0 ? std::nan("") : 0.3;
    m.h_model_device_nT = Eigen::Vector3d(2e4, -1e4 + t, 3e3);
    m.residual_nT = Eigen::Vector3d(1.5, -2.5, t * 1e-3);
  }
  const fs::path dir = fresh_directory();
  for (const bool measurement_columns : {true, false}) {
    const fs::path path = dir / (measurement_columns ? "motion.csv" : "motion-grid.csv");
    write_motion_csv(path.string(), records, measurement_columns);
    const std::string whole = format_motion_csv(records, measurement_columns);
    EXPECT_GT(whole.size(), 2u << 20);
    EXPECT_TRUE(slurp(path) == whole) << path;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace magrec
