// The parts of a fit's Ceres problem that the single-session fit (fit.cpp) and the joint fit of
// several sessions (joint_fit.cpp) share: the solver's coordinates of the inertia ratios, adding
// one session's projected-residual block with its attitude manifold, constant blocks and bounds,
// and the solver settings. Units: as parameters.hpp (the λ slot holds k3 in (k3, μ) coordinates).
#pragma once

#include <ceres/ceres.h>

#include <algorithm>
#include <array>

#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/parameter_prior.hpp"
#include "projected_residual_cost.hpp"

namespace magrec::detail {

// Pointers to one session's 11 scalar parameter blocks (ω1..β, ModelParameterIndex 3..13). In a
// joint fit the shared ones point into the shared storage, so several residual blocks use them.
using ScalarBlocks = std::array<double*, kNumScalarBlocks>;

// Whether the solver works in (k3, μ) for a residual block (fit.hpp, FitOptions::inertia_in_k1_k3).
inline bool solve_inertia_in_k3(const FitOptions& options, const std::array<bool, kNumFitParameters>& fixed) {
  return options.inertia_in_k1_k3 && !fixed[kLambda] && !fixed[kMu];
}

// λ, μ (in their slots) to the solver's (k3, μ), moved just inside the box of the physical domain.
inline void inertia_to_k3(double& lambda_slot, double& mu_slot) {
  mu_slot = std::min(mu_slot, 1.0 - 1e-6);
  lambda_slot = std::clamp(k3_from_lambda(lambda_slot, mu_slot), -1.0 + 1e-6, 1.0);
}

// Adds `cost` (owned by the problem) on the attitude block `q` and the scalar blocks `x`, sets the
// attitude manifold, holds the fixed blocks constant and bounds the free inertia blocks: the box
// of the physical domain in (k3, μ), or λ ≥ 10⁻³ and μ ∈ [−1, 1] in (λ, μ). Blocks already in
// the problem (shared ones) may be passed again: constancy and bounds are then set again, to the
// same values. `calibration_block`: the S entries of a calibration shared by the sessions (the
// cost's last block), or null.
void add_session_residual_block(ceres::Problem& problem, ceres::CostFunction* cost, double* q, const ScalarBlocks& x,
                                const std::array<bool, kNumFitParameters>& fixed, bool inertia_k3,
                                double* calibration_block = nullptr);

// The priors' residuals σ̂ L⁻¹ (x_I − m) (parameter_prior.hpp) [nT] on the scalar blocks, in the
// solver's coordinates: with `inertia_k3` the λ block holds k3, and a prior on λ or μ reads both
// blocks. `noise_nT` (σ̂) is read at each evaluation, so the fit can re-weigh the priors between
// solves. The blocks are those of `slots()` (ModelParameterIndex, ≥ 3) in that order.
class PriorCost final : public ceres::CostFunction {
 public:
  PriorCost(std::vector<ParameterPrior> priors, bool inertia_k3, const double* noise_nT);
  const std::vector<int>& slots() const { return slots_; }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  std::vector<ParameterPrior> priors_;
  bool inertia_k3_;
  const double* noise_nT_;
  std::vector<int> slots_;
};

// Adds the priors of `priors` (none: nothing) on the scalar blocks `x` with σ̂ read from `noise_nT`.
void add_prior_block(ceres::Problem& problem, const std::vector<ParameterPrior>& priors, const ScalarBlocks& x,
                     bool inertia_k3, const double* noise_nT);

// The trust-region settings of every local fit (fit.hpp), with the given linear solver.
ceres::Solver::Options local_fit_solver_options(const FitOptions& options, ceres::LinearSolverType linear_solver);

}  // namespace magrec::detail
