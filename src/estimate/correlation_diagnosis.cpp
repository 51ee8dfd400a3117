// Correlated and undetermined parameters grouped by cause into plain sentences
// (include/magrec/estimate/correlation_diagnosis.hpp).
#include "magrec/estimate/correlation_diagnosis.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "magrec/estimate/parameters.hpp"

namespace magrec {
namespace {

enum class Cause { kInertia, kSymmetryAxis, kTorque, kSpinTorque, kAttitudeRate, kOther };

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }
bool is_device_angle(const std::string& n) { return n == "gamma" || n == "alpha" || n == "beta"; }
bool is_rotation(const std::string& n) { return starts_with(n, "theta") || starts_with(n, "omega"); }

// The cause of one correlated pair (or of one undetermined parameter when b is empty).
Cause cause_of(const std::string& a, const std::string& b) {
  const auto either = [&](auto predicate) { return predicate(a) || (!b.empty() && predicate(b)); };
  if (either([](const std::string& n) { return n == "lambda" || n == "mu"; })) return Cause::kInertia;
  if (either(is_device_angle)) return Cause::kSymmetryAxis;
  if (either([](const std::string& n) { return n.size() == 2 && n[0] == 'p'; })) return Cause::kTorque;
  if (either([](const std::string& n) { return n == "epsilon"; })) return Cause::kSpinTorque;
  if (is_rotation(a) && (b.empty() || is_rotation(b))) return Cause::kAttitudeRate;
  return Cause::kOther;
}

// Parameter names in the fit's own order (lambda, mu before gamma ...), for stable sentences.
std::vector<std::string> ordered(const std::set<std::string>& names) {
  std::vector<std::string> v(names.begin(), names.end());
  std::sort(v.begin(), v.end(),
            [](const std::string& x, const std::string& y) { return fit_parameter_index(x) < fit_parameter_index(y); });
  return v;
}

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

CorrelationDiagnosis diagnose_correlations(const FitResult& result, double threshold) {
  struct Group {
    std::set<std::string> involved, undetermined, correlated;
    double max_r = 0.0;
  };
  std::map<Cause, Group> groups;
  const auto& order = result.parameter_order;
  const auto m = static_cast<Eigen::Index>(order.size());
  std::set<std::string> undetermined;
  for (std::size_t c = 0; c < result.free_indices.size() && c < order.size(); ++c) {
    const auto k = static_cast<std::size_t>(result.free_indices[c]);
    if (k < result.sigma.size() && !std::isfinite(result.sigma[k])) undetermined.insert(order[c]);
  }
  for (const std::string& n : undetermined) {
    Group& g = groups[cause_of(n, "")];
    g.involved.insert(n);
    g.undetermined.insert(n);
  }
  if (result.correlation.rows() == m && result.correlation.cols() == m) {
    for (Eigen::Index a = 0; a < m; ++a)
      for (Eigen::Index b = a + 1; b < m; ++b) {
        const double r = result.correlation(a, b);
        if (!std::isfinite(r) || std::abs(r) <= threshold) continue;
        const std::string& na = order[static_cast<std::size_t>(a)];
        const std::string& nb = order[static_cast<std::size_t>(b)];
        Group& g = groups[cause_of(na, nb)];
        g.involved.insert(na);
        g.involved.insert(nb);
        g.correlated.insert(na);
        g.correlated.insert(nb);
        g.max_r = std::max(g.max_r, std::abs(r));
      }
  }
  CorrelationDiagnosis d;
  for (auto& [cause, g] : groups) {
    std::string detail;
    if (!g.undetermined.empty()) detail = join_names(ordered(g.undetermined)) + " not determined";
    if (g.max_r > 0)
      detail += fmt::format("{}|correlation| up to {:.4f} among {}", detail.empty() ? "" : "; ", g.max_r,
                            join_names(ordered(g.correlated)));
    detail = " (" + detail + ")";
    std::string sentence;
    switch (cause) {
      case Cause::kInertia: {
        std::set<std::string> fix;
        for (const std::string& n : g.involved)
          if (n == "lambda" || n == "mu") fix.insert(n);
        sentence = fmt::format("the span is too short to determine the inertia: fix {} or give a longer session{}",
                               join_names(ordered(fix)), detail);
        break;
      }
      case Cause::kSymmetryAxis: {
        std::set<std::string> fix;
        for (const std::string& n : g.involved)
          if (is_device_angle(n)) fix.insert(n);
        sentence = fmt::format(
            "the rotation about the symmetry axis is not determined: fix {} or give a longer "
            "session{}",
            join_names(ordered(fix)), detail);
        break;
      }
      case Cause::kTorque:
        sentence = fmt::format(
            "the torque parameters are not separated from the rotation: fix p or give a longer "
            "session{}",
            detail);
        break;
      case Cause::kSpinTorque:
        sentence = fmt::format(
            "the constant torque is not separated from the rotation: over a short span epsilon "
            "acts like a change of the rate; fix epsilon or give a longer session{}",
            detail);
        break;
      case Cause::kAttitudeRate:
        sentence = fmt::format(
            "the attitude and the rate are not separated: the session covers too little of the "
            "rotation; give a longer session{}",
            detail);
        break;
      case Cause::kOther:
        sentence = fmt::format("some parameters are not separated by the data{}", detail);
        break;
    }
    d.sentences.push_back(sentence);
    for (const std::string& n : ordered(g.undetermined)) d.undetermined.push_back({n, sentence});
  }
  return d;
}

std::vector<std::string> fixed_parameter_names(const FitResult& result) {
  std::vector<std::string> names;
  const auto& all = fit_parameter_names();
  bool attitude_fixed = false;
  for (int k = 0; k < kNumFitParameters; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (result.free[i]) continue;
    if (k == kEpsilon && result.parameters.torque_axis == 0) continue;  // no constant torque in the model
    if (k == kEpsilonRate && (result.parameters.torque_axis == 0 || result.value[i] == 0.0)) continue;  // no ramp
    if (k <= kTheta3) {
      if (!attitude_fixed) names.emplace_back("attitude");
      attitude_fixed = true;
    } else {
      names.push_back(all[i]);
    }
  }
  return names;
}

}  // namespace magrec
