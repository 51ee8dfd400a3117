// The agreement test of a joint fit's sessions (joint_consistency.hpp): ΔΦ against χ²_ν.
#include "magrec/estimate/joint_consistency.hpp"

#include <fmt/format.h>
#include <boost/math/special_functions/gamma.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "magrec/core/error.hpp"

namespace magrec {

JointConsistency joint_consistency(const JointFitResult& joint, const std::vector<SeparateFit>& separate,
                                   double p_threshold) {
  if (separate.size() != joint.sessions.size())
    throw InputError(
        fmt::format("joint consistency: {} separate fits for {} sessions", separate.size(), joint.sessions.size()));
  JointConsistency out;
  double phi = 0.0, dof = 0.0;
  for (const SeparateFit& s : separate) {
    phi += s.phi_nT2;
    dof += s.degrees_of_freedom;
  }
  const auto shared_free =
      static_cast<double>(std::count(joint.parameter_session.begin(), joint.parameter_session.end(), -1));
  out.degrees_of_freedom = shared_free * static_cast<double>(joint.sessions.size() - 1);
  out.delta_phi_nT2 = std::max(0.0, joint.phi_nT2 - phi);
  const double sigma2 = dof > 0.0 ? phi / dof : std::nan("");
  out.pooled_sigma_nT = std::sqrt(sigma2);
  out.statistic = out.delta_phi_nT2 / sigma2;
  for (std::size_t k = 0; k < separate.size(); ++k)
    out.sigma_ratio.push_back(joint.sessions[k].sigma_nT / separate[k].sigma_nT);
  if (out.degrees_of_freedom <= 0.0 || !std::isfinite(out.statistic)) return out;
  out.p_value = boost::math::gamma_q(0.5 * out.degrees_of_freedom, 0.5 * out.statistic);
  out.suspect = out.p_value < p_threshold;
  if (out.suspect) {
    std::vector<std::size_t> order(separate.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return out.sigma_ratio[a] > out.sigma_ratio[b]; });
    std::string worst;
    for (std::size_t i = 0; i < std::min<std::size_t>(3, order.size()); ++i) {
      const std::size_t k = order[i];
      worst += fmt::format("{}{} {:.1f} -> {:.1f} nT", i == 0 ? "" : ", ",
                           k < joint.session_ids.size() ? joint.session_ids[k] : fmt::format("s{}", k + 1),
                           separate[k].sigma_nT, joint.sessions[k].sigma_nT);
    }
    out.reason = fmt::format(
        "the sessions disagree on the shared parameters: sharing them raises Phi by {:.4g} sigma^2 for {:g} "
        "constraints (chi-square p = {:.2g}; sigma {:.1f} nT pooled from the separate fits); the joint values "
        "are a compromise no session supports and their sigma does not describe it (sigma per session, "
        "separate -> joint: {})",
        out.statistic, out.degrees_of_freedom, out.p_value, out.pooled_sigma_nT, worst);
  }
  return out;
}

}  // namespace magrec
