// IGRF synthesis against the individually published values collected in
// tests/data/field/igrf_test_values.csv (see SOURCES.md there):
//   - pyIGRF's 12 IGRF-14 test vectors (geocentric, given to 0.01 nT): within 0.02 nT;
//   - rows of the JuliaSpace tables (geocentric: 0.05 nT; geodetic: their printed heights are
//     rounded to 10 m, worth up to ~0.1 nT, so 0.15 nT here; the exact heights are checked in
//     test_igrf_reference.cpp);
//   - NOAA calculator output for IGRF-13 (geodetic, given to 0.1 nT), evaluated with the IGRF-13
//     table when tests/data/field/igrf13coeffs.txt is present: within 0.06 nT.
// X, Y, Z compared component by component, nT.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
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
using magrec::test::kDeg;
const std::string kPublishedValuesDir = std::string(MAGREC_TEST_DATA_DIR) + "/field/";

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) out.emplace_back();
    else out.back() += c;
  }
  return out;
}

double number(const std::string& s) { return s.empty() ? std::nan("") : std::stod(s); }

TEST(IgrfPublishedValues, AllRowsOfTheCollection) {
  std::ifstream in(kPublishedValuesDir + "igrf_test_values.csv");
  ASSERT_TRUE(in.good());
  const bool have_igrf13 = std::filesystem::exists(kPublishedValuesDir + "igrf13coeffs.txt");
  const IgrfModel igrf13 =
      have_igrf13 ? IgrfModel::from_file(kPublishedValuesDir + "igrf13coeffs.txt") : IgrfModel::igrf14();
  std::string line;
  std::vector<std::string> header;
  struct Tally {
    int rows = 0;
    double max_error = 0.0;
  };
  std::map<std::string, Tally> tally;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    auto f = split_csv(line);
    if (header.empty()) {
      header = f;
      ASSERT_EQ(header[0], "source");
      continue;
    }
    ASSERT_EQ(f.size(), header.size()) << line;
    const std::string& source = f[0];
    const std::string& model_name = f[1];
    const double date = number(f[2]);
    const bool geocentric = f[3] == "geocentric";
    const double colat = number(f[5]), lat = number(f[6]), lon = number(f[7]);
    const double radius = number(f[8]), alt = number(f[9]);
    const double x = number(f[10]), y = number(f[11]), z = number(f[12]);

    std::string group;
    double tolerance = 0.0;
    const IgrfModel* model = &IgrfModel::igrf14();
    if (source.starts_with("ciaranbe/pyIGRF")) {
      group = "pyIGRF (IGRF-14, 0.01 nT)";
      tolerance = 0.02;
    } else if (source.starts_with("JuliaSpace")) {
      group = geocentric ? "JuliaSpace geocentric" : "JuliaSpace geodetic (rounded heights)";
      tolerance = geocentric ? 0.05 : 0.15;
    } else if (source.starts_with("klaundal/ppigrf")) {
      ASSERT_NE(model_name.find("IGRF-13"), std::string::npos);
      if (!have_igrf13) continue;
      group = "NOAA calculator (IGRF-13, 0.1 nT)";
      tolerance = 0.06;
      model = &igrf13;
    } else {
      FAIL() << "unknown source " << source;
    }
    const double colat_deg = std::isnan(colat) ? 90.0 - lat : colat;
    const magrec::LocalField b =
        geocentric ? model->field_geocentric(date, GeocentricSpherical{radius, colat_deg * kDeg, lon * kDeg})
                   : model->field_geodetic(date, GeodeticPoint{(90.0 - colat_deg) * kDeg, lon * kDeg, alt});
    EXPECT_NEAR(b.x_nT, x, tolerance) << source << " X";
    EXPECT_NEAR(b.y_nT, y, tolerance) << source << " Y";
    EXPECT_NEAR(b.z_nT, z, tolerance) << source << " Z";
    auto& t = tally[group];
    ++t.rows;
    t.max_error = std::max({t.max_error, std::abs(b.x_nT - x), std::abs(b.y_nT - y), std::abs(b.z_nT - z)});
  }
  EXPECT_EQ(tally["pyIGRF (IGRF-14, 0.01 nT)"].rows, 12);
  if (have_igrf13) {
    EXPECT_EQ(tally["NOAA calculator (IGRF-13, 0.1 nT)"].rows, 8);
  }
  for (const auto& [group, t] : tally) {
    std::cout << fmt::format("[ igrf ] {}: {} rows, max component error {:.4f} nT\n", group, t.rows, t.max_error);
    RecordProperty(group, fmt::format("{:.4f}", t.max_error));
  }
}

}  // namespace
