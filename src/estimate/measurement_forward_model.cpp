// MeasurementForwardModel: the dynamics layer's MeasurementModel seen through the estimator's
// ForwardModel interface (same units: nT in D, seconds since t1, ModelParameterIndex columns), and
// ForwardModel's default block prediction.
#include <utility>

#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/forward_model.hpp"

namespace magrec {

MeasurementForwardModel::MeasurementForwardModel(const MeasurementModel& model) : model_(&model) {}

MeasurementForwardModel::MeasurementForwardModel(std::unique_ptr<MeasurementModel> owned)
    : owned_(std::move(owned)), model_(owned_.get()) {}

UtcInstant MeasurementForwardModel::t1() const { return model_->environment().t1(); }

const std::vector<double>& MeasurementForwardModel::times_s() const { return model_->times_s(); }

void MeasurementForwardModel::predict(const RotationalState& initial, const ModelParameters& params,
                                      Eigen::Matrix3Xd& h_device_nT, Eigen::MatrixXd* jacobian) const {
  model_->predict(initial, params, h_device_nT, jacobian, nullptr);
}

void MeasurementForwardModel::predict_in_blocks(const RotationalState& initial, const ModelParameters& params,
                                                Eigen::Matrix3Xd& h_device_nT, std::size_t block_samples,
                                                const MeasurementModel::JacobianBlockSink& on_block) const {
  model_->predict_in_blocks(initial, params, h_device_nT, block_samples, on_block);
}

std::unique_ptr<ForwardModel> MeasurementForwardModel::loosened(double factor) const {
  IntegratorOptions options = model_->options();
  options.relative_tolerance *= factor;
  options.absolute_tolerance *= factor;
  return std::make_unique<MeasurementForwardModel>(std::make_unique<MeasurementModel>(model_->with_options(options)));
}

void ForwardModel::predict_in_blocks(const RotationalState& initial, const ModelParameters& params,
                                     Eigen::Matrix3Xd& h_device_nT, std::size_t /*block_samples*/,
                                     const MeasurementModel::JacobianBlockSink& on_block) const {
  Eigen::MatrixXd jacobian;
  predict(initial, params, h_device_nT, &jacobian);
  on_block(0, jacobian);
}

ForwardModelFactory measurement_model_factory(std::shared_ptr<const Environment> environment,
                                              IntegratorOptions options) {
  return [environment = std::move(environment), options](const std::vector<double>& times_s) {
    return std::unique_ptr<ForwardModel>(
        new MeasurementForwardModel(std::make_unique<MeasurementModel>(environment, times_s, options)));
  };
}

FitResult fit(const MeasurementModel& model, const Eigen::Matrix3Xd& h_measured_nT, const InitialGuess& initial,
              const FitOptions& options) {
  const MeasurementForwardModel adapted(model);
  return fit(adapted, h_measured_nT, initial, options);
}

FitResult fit_choosing_calibration(const MeasurementModel& model, const Eigen::Matrix3Xd& h_measured_nT,
                                   const InitialGuess& initial, const FitOptions& options) {
  const MeasurementForwardModel adapted(model);
  return fit_choosing_calibration(adapted, h_measured_nT, initial, options);
}

}  // namespace magrec
