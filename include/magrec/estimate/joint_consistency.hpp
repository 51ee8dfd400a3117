// Whether the sessions of a joint fit agree on what they share. A joint fit always returns values
// and σ's, even when the sessions want different values of the shared parameters: the joint
// values are then a compromise that fits none of them, and their σ (the curvature of the joint Φ)
// does not describe it. The test compares the joint Φ with the sum of the sessions' separate
// minima: sharing m_s free quantities (shared parameters and calibration entries) over K sessions
// imposes ν = m_s (K − 1) constraints, and if the sessions do share them, ΔΦ = Φ_joint − Σ Φ_k is
// σ² χ²_ν to first order (σ² pooled from the separate fits, Σ Φ_k / Σ ν_k), so the p-value is
// Q(ν/2, ΔΦ / 2σ²) (the upper regularised incomplete Γ). Suspect below `p_threshold`.
//
// Units: Φ in nT², σ in nT.
#pragma once

#include <string>
#include <vector>

#include "magrec/estimate/joint_fit.hpp"

namespace magrec {

// A session's separate fit (its own minimum, every parameter its own), in the joint fit's order.
struct SeparateFit {
  double phi_nT2 = 0.0;
  double degrees_of_freedom = 0.0;
  double sigma_nT = 0.0;
};

struct JointConsistency {
  double delta_phi_nT2 = 0.0;       // Φ_joint − Σ Φ_k (0 if negative: a separate fit above the joint's)
  double pooled_sigma_nT = 0.0;     // √(Σ Φ_k / Σ ν_k)
  double statistic = 0.0;           // ΔΦ / σ², χ²_ν when the sessions agree
  double degrees_of_freedom = 0.0;  // ν
  double p_value = 1.0;
  bool suspect = false;
  std::string reason;               // one sentence when suspect: ΔΦ, p and the sessions that moved most
  std::vector<double> sigma_ratio;  // per session: its σ in the joint fit / its separate σ
};

// Throws InputError when `separate` does not have one entry per session of `joint`.
JointConsistency joint_consistency(const JointFitResult& joint, const std::vector<SeparateFit>& separate,
                                   double p_threshold = 1e-3);

}  // namespace magrec
