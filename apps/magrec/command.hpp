// How the subcommands of the `magrec` program plug into it.
//
// Each subcommand lives in its own apps/magrec/cmd_<name>.cpp and registers a setup function with
// MAGREC_COMMAND; main() calls the setups in `order` to build the CLI11 application. A setup adds
// one subcommand with its options and a callback that does the work and may throw:
// InputError -> exit 2, NumericalError and ExternalToolError -> exit 3, FitNotConverged -> exit 1,
// FitSuspect -> exit 4, Interrupted -> exit 130 (see main.cpp).
#pragma once

#include <stdexcept>

#include <CLI/CLI.hpp>

#include "magrec/core/angle_units.hpp"  // kRadPerDeg, kDegPerRad for every command

namespace magrec::cli {

using CommandSetup = void (*)(CLI::App& app);

int register_command(int order, CommandSetup setup);

// Exit codes of the program (documented in docs/cli.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitNotConverged = 1,
  kExitBadInput = 2,
  kExitInternal = 3,
  kExitSuspect = 4,
  kExitInterrupted = 130
};

// Thrown by a command that finished its work (outputs written) but whose fit did not converge.
class FitNotConverged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Thrown by a command that wrote a solution whose residuals show it is not the minimum or that the
// model does not fit the data (the "suspect" verdict of fit_diagnostics.hpp).
class FitSuspect : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Thrown by a command stopped by Ctrl-C (SIGINT) after it left every output complete: exit 130.
class Interrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Thrown when something magrec needs outside itself is missing or fails (python3, matplotlib, a
// writable output): exit 3, but reported as what it is, not as an internal error.
class ExternalToolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Global flags shared by every command.
struct GlobalOptions {
  bool quiet = false;
};
GlobalOptions& global_options();

}  // namespace magrec::cli

#define MAGREC_CLI_CONCAT_INNER(a, b) a##b
#define MAGREC_CLI_CONCAT(a, b) MAGREC_CLI_CONCAT_INNER(a, b)
#define MAGREC_COMMAND(order, setup)                                            \
  static const int MAGREC_CLI_CONCAT(magrec_command_registered_, __COUNTER__) = \
      ::magrec::cli::register_command(order, setup)
