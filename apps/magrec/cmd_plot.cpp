// `magrec plot DIR`: draws the seed's figure (fit.png, fit.pdf) and correlation.png of an existing
// fit result (DIR/report.json and DIR/motion.csv) with python/magrec_plot.py and matplotlib.
// Exit codes: 0 figures written, 2 bad input (missing directory or malformed result files),
// 3 python3, matplotlib or the script missing, or the figures could not be written.
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "command.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/plot_runner.hpp"

namespace magrec::cli {
namespace {

struct PlotArgs {
  std::string dir;
  std::string out_prefix;
  std::string dump_series;
};

void run_plot(const PlotArgs& args) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(args.dir, ec)) throw InputError(InputLocation{args.dir, 0, ""}, "not a directory");
  for (const char* name : {"report.json", "motion.csv"}) {
    if (!fs::is_regular_file(fs::path(args.dir) / name, ec))
      throw InputError(InputLocation{(fs::path(args.dir) / name).string(), 0, ""},
                       "missing (run `magrec fit ... --out DIR` first)");
  }
  const PlotRun run = run_plot_script(args.dir, args.out_prefix, args.dump_series);
  if (run.ok) {
    if (!global_options().quiet) fmt::print("{}\n", run.message);
    return;
  }
  if (run.exit_code == 2) {
    // The script's message already reads `file:line: what is wrong`.
    std::string text = run.output;
    while (!text.empty() && text.back() == '\n') text.pop_back();
    const std::string prefix = "magrec_plot: error: ";
    if (text.rfind(prefix, 0) == 0) text = text.substr(prefix.size());
    throw InputError(text);
  }
  throw ExternalToolError(run.message);
}

void setup_plot(CLI::App& app) {
  auto args = std::make_shared<PlotArgs>();
  CLI::App* cmd = app.add_subcommand("plot", "Draw fit.png, fit.pdf and correlation.png of a fit result");
  cmd->footer(
      "Reads DIR/report.json and DIR/motion.csv written by `magrec fit` and draws, with Python and\n"
      "matplotlib (Debian: apt-get install python3-matplotlib), the seed's figure: Euler angles,\n"
      "angular velocity and the field-dipole angle on top; measurements minus bias against the model\n"
      "and the residuals below; plus the parameter correlation matrix.\n\n"
      "Examples:\n"
      "  magrec plot magrec-out\n"
      "  magrec plot magrec-out --out-prefix figures/session1-   # figures/session1-fit.png, ...");
  cmd->add_option("DIR", args->dir, "Result directory (with report.json and motion.csv)")->required();
  cmd->add_option("--out-prefix", args->out_prefix, "Put this before fit.png, fit.pdf, correlation.png (default DIR/)");
  cmd->add_option("--dump-series", args->dump_series, "Also write the plotted arrays to this JSON file");
  cmd->callback([args]() { run_plot(*args); });
}

}  // namespace

MAGREC_COMMAND(50, setup_plot);

}  // namespace magrec::cli
