// Correlated and undetermined parameters of a fit, diagnosed in words: one plain sentence per
// cause (the inertia not determined by a short span, the rotation about a symmetry axis
// indistinguishable from a device angle, torque seeds not separated, attitude and rate not
// separated) instead of one line per correlated pair, and the reason each undetermined
// parameter could not be estimated. Used by fit() (warnings), report.json and the console.
#pragma once

#include <string>
#include <vector>

#include "magrec/estimate/fit.hpp"

namespace magrec {

struct UndeterminedParameter {
  std::string name;    // fit_parameter_names()
  std::string reason;  // the cause's sentence
};

struct CorrelationDiagnosis {
  std::vector<std::string> sentences;               // one per cause, for warnings
  std::vector<UndeterminedParameter> undetermined;  // free parameters without a finite sigma
};

// From result.parameter_order, result.correlation (|r| > threshold counts) and the free
// parameters whose sigma is not finite (undetermined).
CorrelationDiagnosis diagnose_correlations(const FitResult& result, double threshold);

// The names of the fixed degrees of freedom (not free in `result`), θ1..3 as "attitude".
std::vector<std::string> fixed_parameter_names(const FitResult& result);

}  // namespace magrec
