// Spherical-harmonic synthesis of an internal potential field from Schmidt semi-normalised
// coefficients (IgrfSnapshot): X, Y, Z [nT] in the local geocentric north/east/down frame,
// plus the geodetic and Greenwich-Cartesian forms.
//
// Potential V = a Σ_n (a/r)^(n+1) Σ_m (g_nm cos mφ + h_nm sin mφ) P_n^m(cos θ), B = -∇V:
//   X = -B_θ =  Σ (a/r)^(n+2) Σ (g cos mφ + h sin mφ) dP_n^m/dθ
//   Y =  B_φ =  Σ (a/r)^(n+2) Σ m (g sin mφ - h cos mφ) P_n^m / sin θ
//   Z = -B_r = -Σ (n+1) (a/r)^(n+2) Σ (g cos mφ + h sin mφ) P_n^m
// Pole-safe: for m ≥ 1 the recursion runs on Q_n^m = P_n^m / sin θ (a polynomial times
// sin^(m-1) θ), which obeys the same three-term recursion in n as P_n^m; P = sin θ · Q and
// dP/dθ follows from the differentiated recursion. Nothing divides by sin θ.
#include <cmath>
#include <cstddef>

#include "magrec/core/error.hpp"
#include "magrec/field/igrf.hpp"

namespace magrec {
namespace {

constexpr int kN = kIgrfMaxDegree;

// Recursion constants for Schmidt semi-normalised functions:
//   P_n^m = a_nm cos θ P_{n-1}^m - b_nm P_{n-2}^m,  a_nm = (2n-1)/√(n²-m²), b_nm = √((n-1)²-m²)/√(n²-m²)
//   P_m^m = s_m sin θ P_{m-1}^{m-1},  s_1 = 1, s_m = √((2m-1)/(2m)) for m ≥ 2.
struct LegendreConstants {
  std::array<double, IgrfSnapshot::kCoefficientCount> a{}, b{};
  std::array<double, kN + 1> sectoral{};
  LegendreConstants() {
    sectoral[0] = 1.0;
    sectoral[1] = 1.0;
    for (int m = 2; m <= kN; ++m) sectoral[static_cast<std::size_t>(m)] = std::sqrt((2.0 * m - 1.0) / (2.0 * m));
    for (int m = 0; m <= kN; ++m)
      for (int n = m + 1; n <= kN; ++n) {
        const auto k = static_cast<std::size_t>(IgrfSnapshot::index(n, m));
        const double root = std::sqrt(static_cast<double>(n * n - m * m));
        a[k] = (2.0 * n - 1.0) / root;
        b[k] = std::sqrt(static_cast<double>((n - 1) * (n - 1) - m * m)) / root;
      }
  }
};

const LegendreConstants& legendre_constants() {
  static const LegendreConstants constants;
  return constants;
}

}  // namespace

LocalField IgrfSnapshot::synthesize(double radius_km, double c, double s, double cos_lon, double sin_lon) const {
  if (!(radius_km > 0.0) || !std::isfinite(radius_km))
    throw InputError(InputLocation{"", 0, "radius"}, "IGRF synthesis needs a finite positive geocentric radius");
  const LegendreConstants& lc = legendre_constants();
  const int degree = degree_;

  // (a/r)^(n+2) for n = 0..degree.
  std::array<double, kN + 1> ratio_power{};
  const double ratio = kIgrfReferenceRadius_km / radius_km;
  ratio_power[0] = ratio * ratio;
  for (int n = 1; n <= degree; ++n)
    ratio_power[static_cast<std::size_t>(n)] = ratio_power[static_cast<std::size_t>(n - 1)] * ratio;

  double x = 0.0, y = 0.0, z = 0.0;
  // Column m: base = P_n^m (m = 0) or Q_n^m = P_n^m / sin θ (m ≥ 1); sigma = P / base.
  double base_mm = 1.0, dp_mm = 0.0;  // sectoral values of the current column
  double cos_m = 1.0, sin_m = 0.0;    // cos mφ, sin mφ
  for (int m = 0; m <= degree; ++m) {
    if (m == 1) {
      // Q_1^1 = 1, dP_1^1/dθ = cos θ.
      dp_mm = c;
      base_mm = 1.0;
    } else if (m >= 2) {
      const double sm = lc.sectoral[static_cast<std::size_t>(m)];
      const double p_prev = s * base_mm;  // P_{m-1}^{m-1}, m-1 ≥ 1
      dp_mm = sm * (c * p_prev + s * dp_mm);
      base_mm = sm * s * base_mm;
    }
    if (m >= 1) {
      const double next_cos = cos_m * cos_lon - sin_m * sin_lon;
      sin_m = sin_m * cos_lon + cos_m * sin_lon;
      cos_m = next_cos;
    }
    const double sigma = m == 0 ? 1.0 : s;
    const double md = static_cast<double>(m);

    double base_1 = base_mm, dp_1 = dp_mm;  // degree n-1 while looping
    double base_2 = 0.0, dp_2 = 0.0;        // degree n-2
    for (int n = m; n <= degree; ++n) {
      double base = base_mm, dp = dp_mm;
      const auto k = static_cast<std::size_t>(index(n, m));
      if (n > m) {
        base = lc.a[k] * c * base_1 - lc.b[k] * base_2;
        dp = lc.a[k] * (c * dp_1 - s * sigma * base_1) - lc.b[k] * dp_2;
        base_2 = base_1;
        dp_2 = dp_1;
        base_1 = base;
        dp_1 = dp;
      }
      if (n == 0) continue;
      const double gk = g_[k], hk = h_[k];
      const double rn = ratio_power[static_cast<std::size_t>(n)];
      const double cos_part = gk * cos_m + hk * sin_m;
      x += rn * cos_part * dp;
      z -= rn * (n + 1.0) * cos_part * sigma * base;
      y += rn * md * (gk * sin_m - hk * cos_m) * base;
    }
  }
  return {x, y, z};
}

LocalField IgrfSnapshot::field_geocentric(double radius_km, double colatitude_rad, double longitude_rad) const {
  return synthesize(radius_km, std::cos(colatitude_rad), std::abs(std::sin(colatitude_rad)), std::cos(longitude_rad),
                    std::sin(longitude_rad));
}

LocalField IgrfSnapshot::field_geodetic(const GeodeticPoint& p) const {
  const GeocentricSpherical sph = geodetic_to_geocentric(p);
  const LocalField geocentric = field_geocentric(sph);
  const Eigen::Vector3d ned = local_frame_tilt(p).geocentric_to_geodetic(geocentric.ned_nT());
  return {ned.x(), ned.y(), ned.z()};
}

Eigen::Vector3d IgrfSnapshot::field_greenwich_nT(const Eigen::Vector3d& r_km) const {
  const double rho = std::hypot(r_km.x(), r_km.y());
  const double r = std::hypot(rho, r_km.z());
  if (!(r > 0.0) || !std::isfinite(r))
    throw InputError(InputLocation{"", 0, "position"}, "IGRF synthesis needs a finite position away from the centre");
  const double c = r_km.z() / r, s = rho / r;
  const double cl = rho > 0.0 ? r_km.x() / rho : 1.0;
  const double sl = rho > 0.0 ? r_km.y() / rho : 0.0;
  const LocalField f = synthesize(r, c, s, cl, sl);
  // B = B_r r̂ + B_θ θ̂ + B_φ φ̂ with B_r = -Z, B_θ = -X, B_φ = Y.
  const double b_r = -f.z_nT, b_theta = -f.x_nT, b_phi = f.y_nT;
  const double b_rho = b_r * s + b_theta * c;  // component away from the polar axis
  return {b_rho * cl - b_phi * sl, b_rho * sl + b_phi * cl, b_r * c - b_theta * s};
}

}  // namespace magrec
