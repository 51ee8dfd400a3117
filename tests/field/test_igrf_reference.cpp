// IGRF-14 synthesis against published reference values: the 4000-point tables made with the
// official Fortran igrf14syn (geocentric and WGS-84 geodetic input), and the values collected in
// igrf_test_values.csv (pyIGRF's test vectors, NOAA calculator output for IGRF-13).
// Components X, Y, Z in nT (local north/east/down), compared one by one.
#include <cmath>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/angles.hpp"
#include "magrec/field/igrf.hpp"

namespace {
using magrec::GeocentricSpherical;
using magrec::GeodeticPoint;
using magrec::IgrfModel;
using magrec::LocalField;

using magrec::test::kDeg;
const std::string kReferenceDir = std::string(MAGREC_TEST_DATA_DIR) + "/field/";

struct TableRow {
  int line;
  double date, radius_or_height_km, colat_deg, lon_deg, x, y, z, f;
};

std::vector<TableRow> read_table(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<TableRow> rows;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    std::istringstream fields(line);
    TableRow r{};
    r.line = line_number;
    if (fields >> r.date >> r.radius_or_height_km >> r.colat_deg >> r.lon_deg >> r.x >> r.y >> r.z >> r.f)
      rows.push_back(r);
  }
  return rows;
}

struct MaxError {
  double value = 0.0;
  std::string where;
  void update(double error, const std::string& label) {
    if (error > value) {
      value = error;
      where = label;
    }
  }
};

// The geodetic table's generator (JuliaSpace/IGRF_Test igrf_test.f90) fed igrf14syn the height
// h = r - 6378.137 km, with r the 2-decimal radius of the same row of the geocentric table, but
// printed h rounded to 2 decimals (3 m lost, ~0.08 nT at low altitude). The dates, colatitudes and
// longitudes of row i agree in both files, so the exact input height is taken from there.
void check_table(const std::string& file, bool geodetic) {
  const IgrfModel& model = IgrfModel::igrf14();
  const auto rows = read_table(kReferenceDir + file);
  ASSERT_EQ(rows.size(), 2000u);
  const auto geocentric_rows = read_table(kReferenceDir + "IGRF14_test_geocentric.txt");
  ASSERT_EQ(geocentric_rows.size(), rows.size());
  constexpr double kTolerance_nT = 0.05;
  MaxError max_error;
  int checked = 0, pole_rows = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const TableRow& r = rows[i];
    if (r.date > 2030.0) continue;
    ++checked;
    if (r.colat_deg < 0.5 || r.colat_deg > 179.5) ++pole_rows;
    LocalField b;
    if (geodetic) {
      const TableRow& twin = geocentric_rows[i];
      ASSERT_TRUE(twin.date == r.date && twin.colat_deg == r.colat_deg && twin.lon_deg == r.lon_deg) << r.line;
      const double height_km = twin.radius_or_height_km - 6378.137;
      ASSERT_NEAR(height_km, r.radius_or_height_km, 0.0051) << r.line;
      b = model.field_geodetic(r.date, GeodeticPoint{(90.0 - r.colat_deg) * kDeg, r.lon_deg * kDeg, height_km});
    } else {
      b = model.field_geocentric(r.date,
                                 GeocentricSpherical{r.radius_or_height_km, r.colat_deg * kDeg, r.lon_deg * kDeg});
    }
    const std::string label = fmt::format("{} line {}", file, r.line);
    EXPECT_NEAR(b.x_nT, r.x, kTolerance_nT) << label << " X";
    EXPECT_NEAR(b.y_nT, r.y, kTolerance_nT) << label << " Y";
    EXPECT_NEAR(b.z_nT, r.z, kTolerance_nT) << label << " Z";
    EXPECT_NEAR(b.total_nT(), r.f, kTolerance_nT) << label << " F";
    max_error.update(std::abs(b.x_nT - r.x), label + " X");
    max_error.update(std::abs(b.y_nT - r.y), label + " Y");
    max_error.update(std::abs(b.z_nT - r.z), label + " Z");
  }
  EXPECT_EQ(checked, 1912);  // 2000 rows, 88 of them after 2030.0
  EXPECT_GT(pole_rows, 10);
  std::cout << fmt::format(
      "[ igrf ] {}: {} rows (<= 2030.0), {} within 0.5 deg of a pole; max |dX|,|dY|,|dZ| = {:.5f} nT at {}\n", file,
      checked, pole_rows, max_error.value, max_error.where);
  ::testing::Test::RecordProperty(file + "_max_error_nT", fmt::format("{:.5f}", max_error.value));
}

TEST(IgrfReference, FortranGeocentricTable) { check_table("IGRF14_test_geocentric.txt", false); }
TEST(IgrfReference, FortranGeodeticTable) { check_table("IGRF14_test_geodetic.txt", true); }

}  // namespace
