// Writing simulated data: a session's measurements.csv, satellite.tle and truth.json, and a
// mission's folder of sessions with its manifest.toml (docs/design.md §4.5, §4.9). Units: nT (D),
// rad, rad/s, seed units for p, UTC.
#include "magrec/io/simulation_files.hpp"

#include <filesystem>
#include <utility>

#include <fmt/format.h>

#include "magrec/core/atomic_file.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/io/measurements_csv.hpp"

namespace magrec {

namespace simulation_files_internal {

template <typename Vector>
std::vector<double> as_vector(const Vector& v) {
  std::vector<double> out(static_cast<std::size_t>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) out[static_cast<std::size_t>(i)] = v[i];
  return out;
}

// A TOML basic string (the ids, paths and names written here are plain, but be safe).
std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace simulation_files_internal

nlohmann::json simulation_truth_json(const SessionCase& c, const Tle& tle, const SimulatedSession& s) {
  using simulation_files_internal::as_vector;
  nlohmann::json params = nlohmann::json::object();
  const ModelParameters& t = c.truth;
  const std::pair<const char*, double> values[] = {{"lambda", t.lambda},   {"mu", t.mu},         {"gamma", t.gamma_rad},
                                                   {"alpha", t.alpha_rad}, {"beta", t.beta_rad}, {"p1", t.p_seed[0]},
                                                   {"p2", t.p_seed[1]},    {"p3", t.p_seed[2]}};
  for (const auto& [name, value] : values)
    params[name] = {{"value", value},
                    {"unit", fit_parameter_units()[static_cast<std::size_t>(fit_parameter_index(name))]}};
  if (t.torque_axis != 0)
    params["epsilon"] = {
        {"value", t.epsilon_rad_s2}, {"unit", fit_parameter_units()[kEpsilon]}, {"axis", t.torque_axis}};
  if (t.torque_axis != 0 && t.epsilon_rate_rad_s3 != 0.0)
    params["epsilon_rate"] = {
        {"value", t.epsilon_rate_rad_s3}, {"unit", fit_parameter_units()[kEpsilonRate]}, {"axis", t.torque_axis}};
  nlohmann::json states = {
      {"t_s", s.t_s}, {"omega_rad_s", nlohmann::json::array()}, {"quaternion", nlohmann::json::array()}};
  for (const RotationalState& st : s.states) {
    states["omega_rad_s"].push_back(as_vector(st.omega_body_rad_s));
    states["quaternion"].push_back(as_vector(st.q_body_to_teme));
  }
  return {
      {"simulated", true},
      {"N", s.t_s.size()},
      {"t1", s.time.front().iso8601(3)},
      {"tN", s.time.back().iso8601(3)},
      {"parameters", params},
      {"initial_state",
       {{"t1", s.time.front().iso8601(3)},
        {"omega_rad_s", as_vector(c.initial.omega_body_rad_s)},
        {"quaternion", as_vector(c.initial.q_body_to_teme)}}},
      {"sigma_nT", c.sigma_nT},
      {"bias_nT", as_vector(c.bias_nT)},
      {"calibration",
       {{"matrix", {as_vector(c.calibration.row(0)), as_vector(c.calibration.row(1)), as_vector(c.calibration.row(2))}},
        {"bias_drift_nT_s", as_vector(c.bias_drift_nT_s)}}},
      {"outlier_fraction", c.outlier_fraction},
      {"seed", c.seed},
      {"tle",
       {{"name", tle.name}, {"line1", tle.line1}, {"line2", tle.line2.substr(0, 69)}, {"epoch", tle.epoch.iso8601(3)}}},
      {"states", states}};
}

std::string tle_file_text(const Tle& tle) {
  std::string text;
  if (!tle.name.empty()) text += tle.name + "\n";
  return text + tle.line1 + "\n" + tle.line2.substr(0, 69) + "\n";
}

void write_simulated_session(const std::string& dir, const SessionCase& c, const Tle& tle, const SimulatedSession& s) {
  const std::filesystem::path out(dir);
  std::filesystem::create_directories(out);
  MeasurementSeries series;
  series.time = s.time;
  series.h_device_nT = s.h_device_nT;
  write_measurements_csv((out / "measurements.csv").string(), series);
  write_file_atomically((out / "satellite.tle").string(), tle_file_text(tle));
  write_file_atomically((out / "truth.json").string(), simulation_truth_json(c, tle, s).dump(1) + "\n");
}

std::string write_simulated_mission(const std::string& dir, const MissionCase& mission,
                                    const std::vector<SimulatedMissionSession>& sessions) {
  using simulation_files_internal::toml_string;
  const std::filesystem::path out(dir);
  std::filesystem::create_directories(out);
  const ModelParameters& t = mission.base.truth;
  const MissionSpec& m = mission.mission;
  // The manifest of `magrec batch` (io/batch_manifest.hpp); what is simulated goes in comments,
  // which the batch ignores.
  std::string text = fmt::format(
      "# magrec batch manifest (docs/cli.md, magrec batch). A SIMULATED mission written by\n"
      "# `magrec simulate --mission`: {} sessions of one satellite, {} days apart (±{} h).\n"
      "# The constants of every session (the truth of a joint fit): lambda = {}, mu = {},\n"
      "# gamma = {} rad, alpha = {} rad, beta = {} rad; noise sigma = {} nT.\n"
      "# Each session's own truth (initial state, dipole, bias, states) is in <id>/truth.json.\n",
      sessions.size(), m.interval_days, m.jitter_h, t.lambda, t.mu, t.gamma_rad, t.alpha_rad, t.beta_rad,
      mission.base.sigma_nT);
  for (const SimulatedMissionSession& s : sessions) {
    write_simulated_session((out / s.plan.id).string(), s.plan.session_case, s.plan.tle, s.data);
    text += fmt::format("\n[[session]]\nid = {}\nmeasurements = {}\ntle = {}\nfrom = \"{}\"\nto = \"{}\"\n",
                        toml_string(s.plan.id), toml_string(s.plan.id + "/measurements.csv"),
                        toml_string(s.plan.id + "/satellite.tle"), s.data.time.front().iso8601(3),
                        s.data.time.back().iso8601(3));
  }
  const std::string path = (out / "manifest.toml").string();
  write_file_atomically(path, text);
  return path;
}

}  // namespace magrec
