// ForwardModel: what the estimator needs from a model of the measurements.
//
// The estimator (fit, covariance, global search) only needs, at fixed measurement times, the
// model measurement ĥ in the device frame D [nT, no bias] and its exact Jacobian with respect to
// the 14 degrees of freedom in the order and units of `ModelParameterIndex` (attitude columns:
// body-frame rotation vector about the given quaternion). `MeasurementModel` (the dynamics
// layer) is the production implementation, adapted by `MeasurementForwardModel`; the kinematic
// model of the global search and test doubles are others. Times are seconds since t1().
// Implementations must allow concurrent const calls from several threads.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

class ForwardModel {
 public:
  virtual ~ForwardModel() = default;
  // The time origin (where the initial state applies).
  virtual UtcInstant t1() const = 0;
  // Measurement times [s since t1], strictly increasing.
  virtual const std::vector<double>& times_s() const = 0;
  // ĥ [nT, D] for every time (column n) and, when `jacobian` is non-null, the 3N x 14 matrix
  // ∂ĥ_i(t_n)/∂x_j in row 3n+i. Throws NumericalError when the model cannot be evaluated.
  virtual void predict(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
                       Eigen::MatrixXd* jacobian) const = 0;
  // The Jacobian in blocks of consecutive samples, as MeasurementModel::predict_in_blocks. This
  // default computes the whole Jacobian and hands it over as one block.
  virtual void predict_in_blocks(const RotationalState& initial, const ModelParameters& params,
                                 Eigen::Matrix3Xd& h_device_nT, std::size_t block_samples,
                                 const MeasurementModel::JacobianBlockSink& on_block) const;
  // The same measurements with integration tolerances `factor` times looser: a cheaper model for
  // a fit's first iterations (fit.cpp). nullptr (this default) when the model has no such knob.
  virtual std::unique_ptr<ForwardModel> loosened(double /*factor*/) const { return nullptr; }
};

// Builds a model of the same session restricted to the given times (used by the global search to
// fit growing prefixes of a session).
using ForwardModelFactory = std::function<std::unique_ptr<ForwardModel>(const std::vector<double>& times_s)>;

// Adapts a MeasurementModel (not owned unless constructed from a unique_ptr).
class MeasurementForwardModel final : public ForwardModel {
 public:
  explicit MeasurementForwardModel(const MeasurementModel& model);
  explicit MeasurementForwardModel(std::unique_ptr<MeasurementModel> owned);
  UtcInstant t1() const override;
  const std::vector<double>& times_s() const override;
  void predict(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
               Eigen::MatrixXd* jacobian) const override;
  void predict_in_blocks(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
                         std::size_t block_samples, const MeasurementModel::JacobianBlockSink& on_block) const override;
  std::unique_ptr<ForwardModel> loosened(double factor) const override;
  const MeasurementModel& model() const { return *model_; }

 private:
  std::unique_ptr<MeasurementModel> owned_;
  const MeasurementModel* model_;
};

// A factory making MeasurementModels on `environment` with the given integrator options.
ForwardModelFactory measurement_model_factory(std::shared_ptr<const Environment> environment,
                                              IntegratorOptions options = {});

}  // namespace magrec
