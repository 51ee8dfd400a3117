// JointSessionPredictor: who integrates the joint fit's sessions (joint_fit.hpp). Before each
// evaluation the joint fit needs, for every session k, its model ĥ (3 x N_k, nT, device frame D)
// and the 3N_k x 16 Jacobian at the session's trial point (initial state and parameters). By
// default (JointFitOptions::predictor null) it integrates them itself on FitOptions-style threads;
// a predictor set there does it elsewhere, e.g. on other MPI ranks (apps/magrec-mpi/), each of
// which holds the same sessions' models. The fit keys its caches on the point, not on who
// evaluated it, so a predictor that runs the same predict_joint_session() on the same model gives
// a bit-identical fit.
//
// A point travels as 19 doubles (pack_joint_point: ω, q, λ, μ, p, γ, α, β, ε, ε̇, the torque axis and
// the gravity-gradient switch), copied exactly, so the receiving side evaluates the same numbers.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "magrec/estimate/forward_model.hpp"

namespace magrec {

// Where session k is evaluated: its initial state and model parameters.
struct JointSessionPoint {
  RotationalState state;
  ModelParameters params;
};

// What the evaluation of one session gives: ok = false when predict threw NumericalError or its
// values are not all finite (the fit then rejects the point as fit() does).
struct JointSessionPrediction {
  bool ok = false;
  Eigen::Matrix3Xd h_model_nT;  // 3 x N_k
  Eigen::MatrixXd jacobian;     // 3N_k x 16, row 3n+i, columns in ModelParameterIndex order
};

class JointSessionPredictor {
 public:
  virtual ~JointSessionPredictor() = default;
  // Evaluates the sessions whose `wanted[k]` is true at points[k] (k: the session's position in
  // the joint fit's input) into out[k]; out has one slot per session and the others are left as
  // they are. Called from the thread that runs the fit, once per new evaluation point. Must not
  // throw (it runs inside the solver).
  virtual void predict(const std::vector<char>& wanted, const std::vector<JointSessionPoint>& points,
                       std::vector<JointSessionPrediction>& out) = 0;
  // A line for the log: what was evaluated where (empty: nothing to say).
  virtual std::string summary() const { return {}; }
};

// The evaluation of one session, the same wherever it runs (locally or on another rank).
void predict_joint_session(const ForwardModel& model, const JointSessionPoint& point, JointSessionPrediction& out);

inline constexpr int kJointPointDoubles = 19;
std::array<double, kJointPointDoubles> pack_joint_point(const JointSessionPoint& point);
JointSessionPoint unpack_joint_point(const double* packed);

}  // namespace magrec
