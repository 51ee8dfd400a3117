// CASE.toml readers for `magrec simulate` (toml++): the session (SessionCase) and the optional
// [mission] table (MissionCase), every value checked, every error naming the file, the line and
// the key. See io/case_toml.hpp.
#include "magrec/io/case_toml.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "case_reader.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/time/toml_instant.hpp"

namespace magrec::detail {

toml::table parse_case_toml(const std::string& toml_text, const std::string& source) {
  try {
    return toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(InputLocation{source, static_cast<int>(e.source().begin.line), ""}, std::string(e.description()));
  }
}

SessionCase session_case_from_table(const toml::table& root, const std::string& source, const std::string& base_dir,
                                    const std::vector<std::string>& extra_sections) {
  const CaseReader r(root, source);
  SessionCase c;

  const auto tle_inline = r.string("satellite.tle");
  const auto tle_file = r.string("satellite.tle_file");
  if (tle_inline && tle_file)
    r.fail(r.node("satellite.tle_file"), "satellite", "give either tle or tle_file, not both");
  if (tle_inline) {
    c.tle_text = *tle_inline;
    c.tle_source = source + " [satellite.tle]";
  } else if (tle_file) {
    const std::filesystem::path p(*tle_file);
    const std::string path = p.is_absolute() ? p.string() : (std::filesystem::path(base_dir) / p).string();
    c.tle_text = read_file_text(path, "TLE file named by satellite.tle_file");
    c.tle_source = path;
  } else {
    r.fail(nullptr, "satellite.tle", "missing: give satellite.tle (inline) or satellite.tle_file");
  }

  // session.t1: a quoted ISO-8601 string or a TOML native date-time.
  const toml::node* t1_node = r.node("session.t1");
  if (t1_node == nullptr) r.fail(nullptr, "session.t1", "missing (required)");
  try {
    if (const std::optional<UtcInstant> native = instant_from_toml(*t1_node)) {
      c.t1 = *native;
    } else {
      const auto t1 = t1_node->value<std::string>();
      if (!t1) r.fail(t1_node, "session.t1", "must be a date-time (2013-05-16T20:25:29Z, quoted or not)");
      c.t1 = UtcInstant::parse(*t1);
    }
  } catch (const InputError& e) {
    r.fail(t1_node, "session.t1", e.description());
  }
  const double span_min = r.number("session.span_min");
  if (!(span_min > 0.0)) r.fail(r.node("session.span_min"), "session.span_min", "must be > 0");
  if (span_min > 14.0 * 24 * 60) r.fail(r.node("session.span_min"), "session.span_min", "longer than 14 days");
  c.span_s = span_min * 60.0;
  c.steps_s = r.numbers("session.steps_s", std::nullopt, true);
  if (c.steps_s.empty()) r.fail(r.node("session.steps_s"), "session.steps_s", "must not be empty");
  for (double s : c.steps_s)
    if (!(s >= 0.01 && s <= c.span_s))
      r.fail(r.node("session.steps_s"), "session.steps_s", fmt::format("step {} s is not in [0.01 s, span]", s));
  if (const auto n = r.integer("session.N")) {
    if (*n < 2 || *n > 50'000'000) r.fail(r.node("session.N"), "session.N", "must be in 2 .. 50 000 000");
    c.n_samples = static_cast<int>(*n);
  }
  if (const auto g = r.integer("session.gaps")) {
    if (*g < 0 || *g > 20) r.fail(r.node("session.gaps"), "session.gaps", "must be in 0 .. 20");
    c.gaps = static_cast<int>(*g);
  }
  if (const auto s = r.integer("session.seed")) {
    if (*s < 0) r.fail(r.node("session.seed"), "session.seed", "must be >= 0");
    c.seed = static_cast<unsigned long long>(*s);
  }

  ModelParameters& t = c.truth;
  t.lambda = r.number("truth.lambda");
  t.mu = r.number("truth.mu");
  if (!inertia_ratios_physical(t.lambda, t.mu))
    r.fail(r.node("truth.lambda"), "truth.lambda",
           fmt::format("lambda = {}, mu = {} are not physical (moments I1 = lambda, I2 = 1 + lambda mu, I3 = 1 must "
                       "be positive and obey the triangle inequalities)",
                       t.lambda, t.mu));
  t.gamma_rad = r.number("truth.gamma", 0.0);
  t.alpha_rad = r.number("truth.alpha", 0.0);
  t.beta_rad = r.number("truth.beta", 0.0);
  t.p_seed = Eigen::Vector3d(r.number("truth.p1", 0.0), r.number("truth.p2", 0.0), r.number("truth.p3", 0.0));
  if (const auto axis = r.integer("truth.torque_axis")) {
    if (*axis < 1 || *axis > 3) r.fail(r.node("truth.torque_axis"), "truth.torque_axis", "must be 1, 2 or 3");
    t.torque_axis = static_cast<int>(*axis);
  }
  t.epsilon_rad_s2 = r.number("truth.epsilon", 0.0);
  if (t.epsilon_rad_s2 != 0.0 && t.torque_axis == 0)
    r.fail(r.node("truth.epsilon"), "truth.epsilon", "a constant torque needs truth.torque_axis = 1, 2 or 3");
  if (std::abs(t.epsilon_rad_s2) > 1e-2)
    r.fail(r.node("truth.epsilon"), "truth.epsilon", "above 1e-2 rad/s^2 (epsilon is torque / I_k in rad/s^2)");
  t.epsilon_rate_rad_s3 = r.number("truth.epsilon_rate", 0.0);
  if (t.epsilon_rate_rad_s3 != 0.0 && t.torque_axis == 0)
    r.fail(r.node("truth.epsilon_rate"), "truth.epsilon_rate", "a torque rate needs truth.torque_axis = 1, 2 or 3");
  if (std::abs(t.epsilon_rate_rad_s3) > 1e-5)
    r.fail(r.node("truth.epsilon_rate"), "truth.epsilon_rate",
           "above 1e-5 rad/s^3 (epsilon_rate is the rate of torque / I_k in rad/s^3)");
  const std::vector<double> omega = r.numbers("truth.omega_rad_s", 3, true);
  c.initial.omega_body_rad_s = Eigen::Vector3d(omega[0], omega[1], omega[2]);
  if (c.initial.omega_body_rad_s.norm() > 20.0)
    r.fail(r.node("truth.omega_rad_s"), "truth.omega_rad_s", "rate above 20 rad/s; omega is in rad/s");
  const std::vector<double> q = r.numbers("truth.quaternion", 4, true);
  const Quaternion4 quat(q[0], q[1], q[2], q[3]);
  if (!(quat.norm() > 1e-6)) r.fail(r.node("truth.quaternion"), "truth.quaternion", "is zero");
  if (std::abs(quat.norm() - 1.0) > 1e-3)
    r.fail(r.node("truth.quaternion"), "truth.quaternion",
           fmt::format("must be a unit quaternion (norm {}), scalar first", quat.norm()));
  c.initial.q_body_to_teme = quat.normalized();

  c.sigma_nT = r.number("noise.sigma_nT", 0.0);
  if (c.sigma_nT < 0.0) r.fail(r.node("noise.sigma_nT"), "noise.sigma_nT", "must be >= 0");
  const std::vector<double> bias = r.numbers("noise.bias_nT", 3, false);
  if (!bias.empty()) c.bias_nT = Eigen::Vector3d(bias[0], bias[1], bias[2]);
  const std::vector<double> drift = r.numbers("noise.bias_drift_nT_s", 3, false);
  if (!drift.empty()) c.bias_drift_nT_s = Eigen::Vector3d(drift[0], drift[1], drift[2]);
  if (const auto s = r.matrix3("sensor.calibration")) {
    // A scale / soft-iron matrix near I: far from it is a typo (or a unit error).
    if ((*s - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 0.5)
      r.fail(r.node("sensor.calibration"), "sensor.calibration",
             "every entry must be within 0.5 of the identity's (a scale / soft-iron matrix near I)");
    c.calibration = *s;
  }
  if (const auto s = r.integer("noise.seed")) {
    if (*s < 0) r.fail(r.node("noise.seed"), "noise.seed", "must be >= 0");
    c.noise_seed = static_cast<unsigned long long>(*s);
  }
  c.outlier_fraction = r.number("noise.outlier_fraction", 0.0);
  if (!(c.outlier_fraction >= 0.0 && c.outlier_fraction < 0.5))
    r.fail(r.node("noise.outlier_fraction"), "noise.outlier_fraction", "must be in [0, 0.5)");

  // Unknown keys are typos more often than not: refuse them.
  static const std::map<std::string, std::vector<std::string>> kKnown = {
      {"satellite", {"tle", "tle_file"}},
      {"session", {"t1", "span_min", "steps_s", "N", "gaps", "seed"}},
      {"truth",
       {"lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3", "epsilon", "epsilon_rate", "torque_axis",
        "omega_rad_s", "quaternion"}},
      {"noise", {"sigma_nT", "bias_nT", "bias_drift_nT_s", "outlier_fraction", "seed"}},
      {"sensor", {"calibration"}}};
  for (const auto& [section, node] : root) {
    if (std::find(extra_sections.begin(), extra_sections.end(), std::string(section.str())) != extra_sections.end())
      continue;
    const auto known = kKnown.find(std::string(section.str()));
    if (known == kKnown.end()) r.fail(&node, std::string(section.str()), "unknown section");
    const toml::table* table = node.as_table();
    if (table == nullptr) r.fail(&node, std::string(section.str()), "must be a table");
    for (const auto& [key, value] : *table) {
      const std::string k(key.str());
      if (std::find(known->second.begin(), known->second.end(), k) == known->second.end())
        r.fail(&value, known->first + "." + k, "unknown key");
    }
  }
  return c;
}

}  // namespace magrec::detail

namespace magrec {

SessionCase parse_session_case(const std::string& toml_text, const std::string& source, const std::string& base_dir) {
  return detail::session_case_from_table(detail::parse_case_toml(toml_text, source), source, base_dir);
}

SessionCase read_session_case(const std::string& path) {
  const std::string text = read_file_text(path, "case file");
  const std::filesystem::path p(path);
  return parse_session_case(text, path, p.has_parent_path() ? p.parent_path().string() : ".");
}

namespace {

MissionSpec read_mission_table(const detail::CaseReader& r) {
  MissionSpec m;
  const toml::node* table_node = r.node("mission");
  if (table_node == nullptr) return m;
  const toml::table* table = table_node->as_table();
  if (table == nullptr) r.fail(table_node, "mission", "must be a table");
  static const std::vector<std::string> kKeys = {
      "sessions",        "interval_days",   "jitter_h",       "omega_scatter", "random_omega_direction",
      "random_attitude", "bias_scatter_nT", "dipole_scatter", "tle_age_h",     "seed"};
  for (const auto& [key, value] : *table) {
    if (std::find(kKeys.begin(), kKeys.end(), std::string(key.str())) == kKeys.end())
      r.fail(&value, "mission." + std::string(key.str()), "unknown key");
  }
  if (const auto k = r.integer("mission.sessions")) {
    if (*k < 1 || *k > 1000) r.fail(r.node("mission.sessions"), "mission.sessions", "must be in 1 .. 1000");
    m.sessions = static_cast<int>(*k);
  }
  const auto non_negative = [&](const char* key, double fallback, double upper) {
    const double v = r.number(key, fallback);
    if (!(v >= 0.0 && v <= upper)) r.fail(r.node(key), key, fmt::format("must be in [0, {}]", upper));
    return v;
  };
  m.interval_days = r.number("mission.interval_days", m.interval_days);
  if (!(m.interval_days > 0.0 && m.interval_days <= 365.0))
    r.fail(r.node("mission.interval_days"), "mission.interval_days", "must be in (0, 365] days");
  m.jitter_h = non_negative("mission.jitter_h", m.jitter_h, 240.0);
  m.omega_scatter = non_negative("mission.omega_scatter", m.omega_scatter, 0.5);
  m.bias_scatter_nT = non_negative("mission.bias_scatter_nT", m.bias_scatter_nT, 1e6);
  m.dipole_scatter = non_negative("mission.dipole_scatter", m.dipole_scatter, 1.0);
  m.tle_age_h = non_negative("mission.tle_age_h", m.tle_age_h, 24.0 * 20.0);
  for (auto [key, flag] : {std::pair{"mission.random_omega_direction", &m.random_omega_direction},
                           std::pair{"mission.random_attitude", &m.random_attitude}}) {
    if (const toml::node* n = r.node(key)) {
      const std::optional<bool> v = n->value_exact<bool>();
      if (!v) r.fail(n, key, "must be true or false");
      *flag = *v;
    }
  }
  if (const auto s = r.integer("mission.seed")) {
    if (*s < 0) r.fail(r.node("mission.seed"), "mission.seed", "must be >= 0");
    m.seed = static_cast<unsigned long long>(*s);
  }
  return m;
}

}  // namespace

MissionCase parse_mission_case(const std::string& toml_text, const std::string& source, const std::string& base_dir) {
  const toml::table root = detail::parse_case_toml(toml_text, source);
  MissionCase c;
  c.base = detail::session_case_from_table(root, source, base_dir, {"mission"});
  const detail::CaseReader r(root, source);
  c.mission = read_mission_table(r);
  // Sessions must not overlap, even with the jitter.
  if (c.mission.interval_days * 86400.0 - 2.0 * c.mission.jitter_h * 3600.0 <= c.base.span_s)
    r.fail(r.node("mission.interval_days"), "mission.interval_days",
           fmt::format("sessions of {:.1f} min {} days apart (jitter ±{} h) would overlap", c.base.span_s / 60.0,
                       c.mission.interval_days, c.mission.jitter_h));
  return c;
}

MissionCase read_mission_case(const std::string& path) {
  const std::string text = read_file_text(path, "mission case file");
  const std::filesystem::path p(path);
  return parse_mission_case(text, path, p.has_parent_path() ? p.parent_path().string() : ".");
}

}  // namespace magrec
