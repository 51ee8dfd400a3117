// `magrec simulate --config CASE.toml --out DIR`: a synthetic session with known truth
// (measurements.csv, satellite.tle, truth.json), deterministic for the case's seed; with
// `--mission CASE.toml [--sessions K]` a simulated mission: one such folder per session and the
// batch manifest.toml (simulate/mission.hpp, docs/design.md §4.9).
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/io/simulation_files.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/mission.hpp"
#include "magrec/simulate/simulate_session.hpp"

namespace magrec::cli {
namespace {

struct SimulateArgs {
  std::string config;
  std::string mission;
  int sessions = 0;  // 0: the case's [mission] sessions
  std::string out = "magrec-sim";
};

void run_simulate_session(const SimulateArgs& args) {
  const SessionCase c = read_session_case(args.config);
  const SimulatedCase simulated = simulate_case(c);  // refuses a TLE too far from the session, as `fit` does
  const Tle& tle = simulated.tle;
  const SimulatedSession& s = simulated.session;
  write_simulated_session(args.out, c, tle, s);
  if (!global_options().quiet)
    fmt::print("simulated {} samples over {:.1f} min from {} (sigma {} nT) into {}/\n", s.t_s.size(),
               s.t_s.back() / 60.0, s.time.front().iso8601(3), c.sigma_nT, args.out);
}

void run_simulate_mission(const SimulateArgs& args) {
  const MissionCase mission = read_mission_case(args.mission);
  std::optional<int> count;
  if (args.sessions > 0) count = args.sessions;
  const std::vector<SimulatedMissionSession> sessions = simulate_mission(mission, count);
  const std::string manifest = write_simulated_mission(args.out, mission, sessions);
  if (global_options().quiet) return;
  for (const SimulatedMissionSession& s : sessions)
    fmt::print("{}: {} samples over {:.1f} min from {}, TLE epoch {}\n", s.plan.id, s.data.t_s.size(),
               s.data.t_s.back() / 60.0, s.data.time.front().iso8601(3), s.plan.tle.epoch.iso8601(3));
  fmt::print("simulated a mission of {} sessions (sigma {} nT) into {}/ ({})\n", sessions.size(), mission.base.sigma_nT,
             args.out, manifest);
}

void run_simulate(const SimulateArgs& args) {
  if (args.config.empty() == args.mission.empty())
    throw InputError(InputLocation{"", 0, "--config/--mission"},
                     "give exactly one of --config CASE.toml and --mission CASE.toml");
  if (args.sessions != 0 && args.mission.empty())
    throw InputError(InputLocation{"", 0, "--sessions"}, "only with --mission");
  if (!args.mission.empty()) {
    run_simulate_mission(args);
  } else {
    run_simulate_session(args);
  }
}

void setup_simulate(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Make a synthetic session with known truth (measurements.csv, satellite.tle, truth.json)");
  cmd->add_option("--config", args->config,
                  "Case file (TOML: [satellite], [session], [truth], [noise]; see docs/cli.md)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--mission", args->mission,
                  "Mission case: a case file with an optional [mission] table; writes one folder per session and "
                  "manifest.toml (docs/cli.md)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--sessions", args->sessions, "With --mission: number of sessions K (overrides [mission] sessions)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--out", args->out, "Output directory (created if missing)")->capture_default_str();
  cmd->footer(
      "Examples:\n  magrec simulate --config examples/aist-2013-05-16/case.toml --out /tmp/aist-sim\n"
      "  magrec simulate --mission examples/mission/case.toml --sessions 10 --out /tmp/mission");
  cmd->callback([args] { run_simulate(*args); });
}

}  // namespace

MAGREC_COMMAND(30, setup_simulate);

}  // namespace magrec::cli
