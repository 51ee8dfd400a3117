// Reconstructed motion along a session, and its CSV form.
#include "magrec/io/motion_csv.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "magrec/core/angle_units.hpp"
#include "magrec/frames/orbit_frame.hpp"

namespace magrec {

std::vector<MotionRecord> reconstruct_motion(const SessionEnvironment& environment, const MeasurementModel& model,
                                             const FitResult& result) {
  const std::vector<RotationalState> states = model.propagate(result.initial_state, result.parameters);
  const std::vector<double>& t = model.times_s();
  std::vector<MotionRecord> out(t.size());
  const Eigen::Vector3d p = result.parameters.p_seed;
  for (std::size_t n = 0; n < t.size(); ++n) {
    MotionRecord& m = out[n];
    const auto col = static_cast<Eigen::Index>(n);
    const EnvironmentSample e = environment.evaluate_direct(t[n]);
    m.time = environment.t1().plus_seconds(t[n]);
    m.q_body_to_teme = states[n].q_body_to_teme;
    m.omega_body_rad_s = states[n].omega_body_rad_s;
    const Eigen::Matrix3d body_to_teme = quaternion_to_matrix(m.q_body_to_teme);
    const Eigen::Matrix3d z_to_teme = orbit_frame_to_teme(e.r_teme_km, e.v_teme_km_s);
    m.euler313_rad = euler313_from_matrix(z_to_teme.transpose() * body_to_teme);
    Eigen::Vector3d r_teme_km, h_teme_nT;
    environment.evaluate(t[n], r_teme_km, h_teme_nT);
    const Eigen::Vector3d h_body = body_to_teme.transpose() * h_teme_nT;
    const double norms = h_body.norm() * p.norm();
    m.delta_rad = norms > 0 ? std::atan2(h_body.cross(p).norm(), h_body.dot(p)) : std::numeric_limits<double>::quiet_NaN();
    m.h_model_device_nT = result.h_model_nT.col(col) + result.bias_nT;
    m.residual_nT = result.residual_nT.col(col);
  }
  return out;
}

std::string format_motion_csv(const std::vector<MotionRecord>& records) {
  std::string out =
      "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,res1,res2,res3\n";
  for (const MotionRecord& m : records) {
    const Eigen::Vector3d w = m.omega_body_rad_s * kDegPerRad, e = m.euler313_rad * kDegPerRad;
    out += fmt::format("{},{:.12f},{:.12f},{:.12f},{:.12f},{:.9f},{:.9f},{:.9f},{:.6f},{:.6f},{:.6f},", m.time.iso8601(3),
                       m.q_body_to_teme[0], m.q_body_to_teme[1], m.q_body_to_teme[2], m.q_body_to_teme[3], w[0], w[1],
                       w[2], e[0], e[1], e[2]);
    if (std::isfinite(m.delta_rad)) out += fmt::format("{:.6f}", m.delta_rad * kDegPerRad);
    out += fmt::format(",{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f}\n", m.h_model_device_nT[0], m.h_model_device_nT[1],
                       m.h_model_device_nT[2], m.residual_nT[0], m.residual_nT[1], m.residual_nT[2]);
  }
  return out;
}

}  // namespace magrec
