// The `magrec` command-line program: builds the subcommands registered by the cmd_*.cpp files,
// runs the chosen one, and maps failures to the documented exit codes.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "command.hpp"
#include "magrec/core/error.hpp"
#include "magrec/version.hpp"

namespace magrec::cli {
namespace {
std::vector<std::pair<int, CommandSetup>>& registry() {
  static std::vector<std::pair<int, CommandSetup>> commands;
  return commands;
}
}  // namespace

int register_command(int order, CommandSetup setup) {
  registry().emplace_back(order, setup);
  return static_cast<int>(registry().size());
}

GlobalOptions& global_options() {
  static GlobalOptions options;
  return options;
}

}  // namespace magrec::cli

int main(int argc, char** argv) {
  using namespace magrec::cli;
  CLI::App app{"magrec: reconstruct the uncontrolled rotation of a satellite from magnetometer data and its TLE",
               "magrec"};
  // Wide enough for "--config TEXT:FILE REQUIRED" and a gap: docs/cli.md's tables are read from --help.
  app.get_formatter()->column_width(36);
  app.set_version_flag("--version", std::string("magrec ") + magrec::kVersionString);
  app.add_flag("-q,--quiet", global_options().quiet, "Print nothing but errors");
  app.require_subcommand(1);
  app.fallthrough();
  auto commands = registry();
  std::stable_sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [order, setup] : commands) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  } catch (const magrec::InputError& e) {
    fmt::print(stderr, "magrec: error: {}\n", e.what());
    return kExitBadInput;
  } catch (const FitNotConverged& e) {
    fmt::print(stderr, "magrec: {}\n", e.what());
    return kExitNotConverged;
  } catch (const FitSuspect& e) {
    fmt::print(stderr, "magrec: {}\n", e.what());
    return kExitSuspect;
  } catch (const Interrupted& e) {
    fmt::print(stderr, "magrec: {}\n", e.what());
    return kExitInterrupted;
  } catch (const ExternalToolError& e) {
    fmt::print(stderr, "magrec: error: {}\n", e.what());
    return kExitInternal;
  } catch (const magrec::NumericalError& e) {
    fmt::print(stderr, "magrec: numerical failure: {}\n", e.what());
    return kExitInternal;
  } catch (const std::exception& e) {
    fmt::print(stderr, "magrec: internal error: {}\n", e.what());
    return kExitInternal;
  }
  return kExitOk;
}
