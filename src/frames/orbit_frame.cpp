// Quasi-inertial orbit frame Z (docs/design.md §2.1) and the LVLH frame from an inertial state.
#include "magrec/frames/orbit_frame.hpp"

#include <Eigen/Geometry>

#include "magrec/core/error.hpp"

namespace magrec {

Eigen::Matrix3d orbit_frame_to_teme(const Eigen::Vector3d& r, const Eigen::Vector3d& v) {
  const Eigen::Vector3d h = r.cross(v);
  if (!(h.norm() > 1e-12 * r.norm() * v.norm()))
    throw NumericalError("orbit frame: position and velocity are parallel");
  const Eigen::Vector3d z2 = h.normalized();
  const Eigen::Vector3d node = Eigen::Vector3d::UnitZ().cross(z2);
  if (!(node.norm() > 1e-12)) throw NumericalError("orbit frame: equatorial orbit, the line of nodes is undefined");
  const Eigen::Vector3d z3 = node.normalized();
  Eigen::Matrix3d m;
  m.col(0) = z2.cross(z3);
  m.col(1) = z2;
  m.col(2) = z3;
  return m;
}

Eigen::Matrix3d lvlh_to_inertial(const Eigen::Vector3d& r, const Eigen::Vector3d& v) {
  const Eigen::Vector3d h = r.cross(v);
  if (!(h.norm() > 1e-12 * r.norm() * v.norm())) throw NumericalError("LVLH frame: position and velocity are parallel");
  Eigen::Matrix3d m;
  m.col(2) = -r.normalized();
  m.col(1) = -h.normalized();
  m.col(0) = m.col(1).cross(m.col(2));
  return m;
}

}  // namespace magrec
