// One joint-fit session's evaluation and the exact packing of its point (joint_predictor.hpp).
#include "magrec/estimate/joint_predictor.hpp"

#include <utility>

#include "magrec/core/error.hpp"

namespace magrec {

// A field added to ModelParameters or RotationalState must travel too: pack it below.
static_assert(sizeof(ModelParameters) == 88 && sizeof(RotationalState) == 64,
              "ModelParameters or RotationalState changed: update pack_joint_point / unpack_joint_point");

void predict_joint_session(const ForwardModel& model, const JointSessionPoint& point, JointSessionPrediction& out) {
  // Fresh matrices, as the joint fit always used: whatever `out` held (the caches swap theirs
  // into it) cannot reach predict().
  out.ok = false;
  Eigen::Matrix3Xd h;
  Eigen::MatrixXd jacobian;
  try {
    model.predict(point.state, point.params, h, &jacobian);
  } catch (const NumericalError&) {
    return;
  }
  out.ok = h.allFinite() && jacobian.allFinite();
  out.h_model_nT = std::move(h);
  out.jacobian = std::move(jacobian);
}

std::array<double, kJointPointDoubles> pack_joint_point(const JointSessionPoint& point) {
  const RotationalState& s = point.state;
  const ModelParameters& p = point.params;
  return {s.omega_body_rad_s[0],
          s.omega_body_rad_s[1],
          s.omega_body_rad_s[2],
          s.q_body_to_teme[0],
          s.q_body_to_teme[1],
          s.q_body_to_teme[2],
          s.q_body_to_teme[3],
          p.lambda,
          p.mu,
          p.p_seed[0],
          p.p_seed[1],
          p.p_seed[2],
          p.gamma_rad,
          p.alpha_rad,
          p.beta_rad,
          p.epsilon_rad_s2,
          p.epsilon_rate_rad_s3,
          static_cast<double>(p.torque_axis),
          p.gravity_gradient_torque ? 1.0 : 0.0};
}

JointSessionPoint unpack_joint_point(const double* x) {
  JointSessionPoint point;
  RotationalState& s = point.state;
  ModelParameters& p = point.params;
  s.omega_body_rad_s = Eigen::Vector3d(x[0], x[1], x[2]);
  for (int i = 0; i < 4; ++i) s.q_body_to_teme[i] = x[3 + i];
  p.lambda = x[7];
  p.mu = x[8];
  p.p_seed = Eigen::Vector3d(x[9], x[10], x[11]);
  p.gamma_rad = x[12];
  p.alpha_rad = x[13];
  p.beta_rad = x[14];
  p.epsilon_rad_s2 = x[15];
  p.epsilon_rate_rad_s3 = x[16];
  p.torque_axis = static_cast<int>(x[17]);
  p.gravity_gradient_torque = x[18] != 0.0;
  return point;
}

}  // namespace magrec
