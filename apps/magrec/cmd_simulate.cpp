// `magrec simulate --config CASE.toml --out DIR`: a synthetic session with known truth
// (measurements.csv, satellite.tle, truth.json), deterministic for the case's seed.
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/simulate_session.hpp"

namespace magrec::cli {
namespace {

struct SimulateArgs {
  std::string config;
  std::string out = "magrec-sim";
};

nlohmann::json truth_json(const SessionCase& c, const Tle& tle, const SimulatedSession& s) {
  nlohmann::json params = nlohmann::json::object();
  const ModelParameters& t = c.truth;
  const std::pair<const char*, double> values[] = {{"lambda", t.lambda},    {"mu", t.mu},
                                                   {"gamma", t.gamma_rad},  {"alpha", t.alpha_rad},
                                                   {"beta", t.beta_rad},    {"p1", t.p_seed[0]},
                                                   {"p2", t.p_seed[1]},     {"p3", t.p_seed[2]}};
  for (const auto& [name, value] : values)
    params[name] = {{"value", value}, {"unit", fit_parameter_units()[static_cast<std::size_t>(fit_parameter_index(name))]}};
  const auto vec = [](const auto& v) {
    std::vector<double> out(static_cast<std::size_t>(v.size()));
    for (Eigen::Index i = 0; i < v.size(); ++i) out[static_cast<std::size_t>(i)] = v[i];
    return out;
  };
  nlohmann::json states = {{"t_s", s.t_s}, {"omega_rad_s", nlohmann::json::array()}, {"quaternion", nlohmann::json::array()}};
  for (const RotationalState& st : s.states) {
    states["omega_rad_s"].push_back(vec(st.omega_body_rad_s));
    states["quaternion"].push_back(vec(st.q_body_to_teme));
  }
  return {{"simulated", true},
          {"N", s.t_s.size()},
          {"t1", s.time.front().iso8601(3)},
          {"tN", s.time.back().iso8601(3)},
          {"parameters", params},
          {"initial_state",
           {{"t1", s.time.front().iso8601(3)},
            {"omega_rad_s", vec(c.initial.omega_body_rad_s)},
            {"quaternion", vec(c.initial.q_body_to_teme)}}},
          {"sigma_nT", c.sigma_nT},
          {"bias_nT", vec(c.bias_nT)},
          {"calibration",
           {{"matrix", {vec(c.calibration.row(0)), vec(c.calibration.row(1)), vec(c.calibration.row(2))}},
            {"bias_drift_nT_s", vec(c.bias_drift_nT_s)}}},
          {"outlier_fraction", c.outlier_fraction},
          {"seed", c.seed},
          {"tle", {{"name", tle.name}, {"line1", tle.line1}, {"line2", tle.line2.substr(0, 69)}, {"epoch", tle.epoch.iso8601(3)}}},
          {"states", states}};
}

void run_simulate(const SimulateArgs& args) {
  const SessionCase c = read_session_case(args.config);
  const SimulatedCase simulated = simulate_case(c);  // refuses a TLE too far from the session, as `fit` does
  const Tle& tle = simulated.tle;
  const SimulatedSession& s = simulated.session;

  std::filesystem::create_directories(args.out);
  MeasurementSeries series;
  series.time = s.time;
  series.h_device_nT = s.h_device_nT;
  write_measurements_csv((std::filesystem::path(args.out) / "measurements.csv").string(), series);
  std::string tle_text;
  if (!tle.name.empty()) tle_text += tle.name + "\n";
  tle_text += tle.line1 + "\n" + tle.line2.substr(0, 69) + "\n";
  write_file_atomically((std::filesystem::path(args.out) / "satellite.tle").string(), tle_text);
  write_file_atomically((std::filesystem::path(args.out) / "truth.json").string(), truth_json(c, tle, s).dump(1) + "\n");
  if (!global_options().quiet)
    fmt::print("simulated {} samples over {:.1f} min from {} (sigma {} nT) into {}/\n", s.t_s.size(), s.t_s.back() / 60.0,
               s.time.front().iso8601(3), c.sigma_nT, args.out);
}

void setup_simulate(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand("simulate", "Make a synthetic session with known truth (measurements.csv, satellite.tle, truth.json)");
  cmd->add_option("--config", args->config, "Case file (TOML: [satellite], [session], [truth], [noise]; see docs/cli.md)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output directory (created if missing)")->capture_default_str();
  cmd->footer("Example:\n  magrec simulate --config examples/aist-2013-05-16/case.toml --out /tmp/aist-sim");
  cmd->callback([args] { run_simulate(*args); });
}

}  // namespace

MAGREC_COMMAND(30, setup_simulate);

}  // namespace magrec::cli
