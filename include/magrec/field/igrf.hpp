// IGRF main-field model: coefficients read from the official IAGA table, interpolated in time,
// and synthesised at a point.
//
// Units and frames:
//   - dates are decimal years (UtcInstant::decimal_year(): year + elapsed fraction of that year);
//   - field components in nT; coefficients g, h in nT (Schmidt semi-normalised);
//   - positions: geocentric spherical (radius km, colatitude rad, east longitude rad), WGS-84
//     geodetic (GeodeticPoint), or Greenwich (Earth-fixed) Cartesian km;
//   - LocalField holds X (north), Y (east), Z (down): in the local geocentric frame
//     (X = -B_θ, Y = B_φ, Z = -B_r) for geocentric input, in the local geodetic frame (down along
//     the ellipsoid normal) for geodetic input, as the official IGRF programs do;
//   - field_greenwich_nT gives the vector in Greenwich Cartesian components (rotate it to TEME
//     with GMST like any Greenwich vector).
//
// Time model (as IAGA specifies it): linear interpolation between the 5-year epochs of the table;
// after the last epoch, the last epoch's coefficients plus the secular-variation column times the
// years elapsed. The valid range runs from the first epoch to the end of the SV span in the header
// ("2025-30" -> 2030.0); a date outside it is an InputError, never an extrapolation.
//
// Use: `const IgrfSnapshot snap = model.at(decimal_year);` fixes the coefficients for one date
// (~0.1 µs, no allocation); `snap.field_*()` then evaluates a position allocation-free (~0.45 µs
// CPU at degree 13 on the project machine). Time granularity: the model field changes by at most
// ~300 nT/year at the Earth's surface (IGRF-14, 1900-2030; less at altitude), so a snapshot used
// Δt away from its own date is off by ≲ 0.035 nT per hour of Δt (≲ 0.0006 nT per minute). For
// evaluations at many different times, calling at(t) for each is cheap (a quarter of the
// synthesis cost) and exact; for many points at one date reuse the snapshot. IgrfSnapshot is a
// plain value (~3.7 KB) and is safe to share between threads; IgrfModel is immutable after loading.
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "magrec/core/error.hpp"
#include "magrec/frames/geodetic.hpp"

namespace magrec {

inline constexpr double kIgrfReferenceRadius_km = 6371.2;
// Largest spherical-harmonic degree a coefficient file may contain (IGRF itself stops at 13).
inline constexpr int kIgrfMaxDegree = 20;
// The bundled IGRF-14 table, located with data_file().
inline constexpr const char* kIgrf14DataFile = "igrf14coeffs.txt";

// A field vector in a local north/east/down frame [nT].
struct LocalField {
  double x_nT = 0.0;  // north
  double y_nT = 0.0;  // east
  double z_nT = 0.0;  // down
  double horizontal_nT() const { return std::hypot(x_nT, y_nT); }
  double total_nT() const { return std::sqrt(x_nT * x_nT + y_nT * y_nT + z_nT * z_nT); }
  // D: angle from north to the horizontal component, positive east, (-π, π].
  double declination_rad() const { return std::atan2(y_nT, x_nT); }
  // I: angle below the horizontal, positive down, [-π/2, π/2].
  double inclination_rad() const { return std::atan2(z_nT, horizontal_nT()); }
  Eigen::Vector3d ned_nT() const { return {x_nT, y_nT, z_nT}; }
};

// The model's coefficients at one date; evaluates the field at any position at that date.
class IgrfSnapshot {
 public:
  static constexpr int kCoefficientCount = (kIgrfMaxDegree + 1) * (kIgrfMaxDegree + 2) / 2;

  double decimal_year() const { return decimal_year_; }
  // Highest degree with a non-zero coefficient at this date (13 for IGRF from 2000, 10 before).
  int degree() const { return degree_; }
  // Schmidt semi-normalised coefficients [nT]; 0 for n > degree(); h(n, 0) = 0.
  double g(int n, int m) const { return g_[index(n, m)]; }
  double h(int n, int m) const { return h_[index(n, m)]; }

  // Geocentric input; X, Y, Z in the local geocentric frame. Exact at the poles (there, "north"
  // is the direction of decreasing colatitude along the meridian `longitude_rad`).
  LocalField field_geocentric(double radius_km, double colatitude_rad, double longitude_rad) const;
  LocalField field_geocentric(const GeocentricSpherical& p) const {
    return field_geocentric(p.radius_km, p.colatitude_rad, p.longitude_rad);
  }
  // WGS-84 geodetic input; X, Y, Z in the local geodetic frame.
  LocalField field_geodetic(const GeodeticPoint& p) const;
  // Greenwich Cartesian position [km] in, Greenwich Cartesian field [nT] out.
  Eigen::Vector3d field_greenwich_nT(const Eigen::Vector3d& r_greenwich_km) const;

  // The core synthesis, for callers that already have the trigonometric values: local geocentric
  // X, Y, Z at radius r, cos/sin of colatitude and of longitude (sin θ ≥ 0).
  LocalField synthesize(double radius_km, double cos_colat, double sin_colat, double cos_lon, double sin_lon) const;

  static constexpr int index(int n, int m) { return n * (n + 1) / 2 + m; }

 private:
  friend class IgrfModel;
  double decimal_year_ = 0.0;
  int degree_ = 0;
  std::array<double, kCoefficientCount> g_{};
  std::array<double, kCoefficientCount> h_{};
};

// A coefficient table in the IAGA format of igrf14coeffs.txt / igrf13coeffs.txt:
//   '#' comment lines; optionally the "c/s deg ord IGRF ... DGRF ... SV" row; the header row
//   "g/h n m <epoch> <epoch> ... <SV span>" (e.g. "... 2020.0 2025.0 2025-30"); then one row per
//   coefficient "g|h n m <value at each epoch> <SV in nT/yr>". Every g(n,m) (0 ≤ m ≤ n) and
//   h(n,m) (1 ≤ m ≤ n) up to the highest degree present must appear exactly once.
class IgrfModel {
 public:
  // Throws InputError naming the file, line and column for any defect.
  static IgrfModel from_file(const std::string& path);
  // `label` names the text in error messages.
  static IgrfModel from_text(std::string_view text, const std::string& label = "<string>");
  // The bundled IGRF-14 (data_file(kIgrf14DataFile)), loaded once per process; thread-safe.
  static const IgrfModel& igrf14();

  const std::string& source() const { return source_; }
  const std::vector<double>& epochs() const { return epochs_; }
  // Highest degree with a non-zero coefficient at epoch i.
  int degree_at_epoch(std::size_t i) const { return degree_at_epoch_[i]; }
  int max_degree() const { return max_degree_; }
  double valid_from() const { return epochs_.front(); }
  double valid_until() const { return valid_until_; }

  // Coefficients at a date; InputError outside [valid_from(), valid_until()] or for NaN.
  IgrfSnapshot at(double decimal_year) const;
  // The same range check for a date the user gave: InputError at `where` (the user's input, e.g.
  // the measurements file's time column or --time) saying `label` is outside the model's years.
  void check_date(double decimal_year, const InputLocation& where, const std::string& label) const;

  // One-off conveniences (at(decimal_year) then the snapshot's method).
  LocalField field_geocentric(double decimal_year, const GeocentricSpherical& p) const {
    return at(decimal_year).field_geocentric(p);
  }
  LocalField field_geodetic(double decimal_year, const GeodeticPoint& p) const {
    return at(decimal_year).field_geodetic(p);
  }
  Eigen::Vector3d field_greenwich_nT(double decimal_year, const Eigen::Vector3d& r_greenwich_km) const {
    return at(decimal_year).field_greenwich_nT(r_greenwich_km);
  }

 private:
  using Coefficients = std::array<double, IgrfSnapshot::kCoefficientCount>;
  std::string source_;
  std::vector<double> epochs_;
  std::vector<Coefficients> g_, h_;  // one per epoch
  Coefficients g_sv_{}, h_sv_{};     // nT/year after the last epoch
  std::vector<int> degree_at_epoch_;
  int degree_sv_ = 0;
  int max_degree_ = 0;
  double valid_until_ = 0.0;
};

}  // namespace magrec
