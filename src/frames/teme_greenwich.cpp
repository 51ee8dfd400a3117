// TEME <-> Greenwich rotation by GMST (IAU-82), no polar motion.
#include "magrec/frames/teme_greenwich.hpp"

#include <Eigen/Geometry>

#include "magrec/frames/rotations.hpp"
#include "magrec/time/sidereal.hpp"

namespace magrec {

Eigen::Matrix3d greenwich_to_teme_from_gmst(double gmst_rad) { return rotation_z(gmst_rad); }

Eigen::Matrix3d greenwich_to_teme(const UtcInstant& t, double dut1_s) {
  return greenwich_to_teme_from_gmst(gmst_iau82_rad(t, dut1_s));
}

Eigen::Vector3d teme_velocity_to_greenwich_km_s(const Eigen::Vector3d& r_teme_km, const Eigen::Vector3d& v_teme_km_s,
                                                const Eigen::Matrix3d& m) {
  // dθ/dt of the IAU-82 GMST expression, 2π (1 + 8640184.812866 / (36525·86400)) / 86400 s; its
  // secular change (6e-11 per century) is negligible. Vallado's teme2ecef uses the IERS nominal
  // 7.292115146706979e-5 instead, 1e-7 apart: 5e-8 km/s at LEO.
  constexpr double kEarthRate_rad_s = 7.2921158553e-5;
  const Eigen::Vector3d omega_earth(0.0, 0.0, kEarthRate_rad_s);
  return m.transpose() * (v_teme_km_s - omega_earth.cross(r_teme_km));
}

}  // namespace magrec
