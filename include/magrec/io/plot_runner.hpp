// Drawing the figures of a fit result (fit.png, fit.pdf, correlation.png) with the Python script
// python/magrec_plot.py, run by the system interpreter /usr/bin/python3 with Debian's
// python3-matplotlib.
//
// The script reads DIR/report.json and DIR/motion.csv (docs/design.md §4) and writes the figures next
// to them (or under an output prefix). Figures are optional: when python3 or matplotlib is missing,
// PlotWarmStart::render() returns false with a message saying how to get them, and the caller (`magrec
// fit`) still succeeds. The script is looked up, first found wins, in:
//   1. $MAGREC_PYTHON_DIR/magrec_plot.py                          (environment override)
//   2. <directory of the running executable>/../share/magrec/python/magrec_plot.py  (installed)
//   3. <source tree>/python/magrec_plot.py                         (next to MAGREC_SOURCE_DATA_DIR)
// No units here: the figures' units are those of report.json and motion.csv.
#pragma once

#include <string>

namespace magrec {

// Where the plotting script is, or an empty string when none of the places above has it.
std::string plot_script_path();

// The interpreter used: /usr/bin/python3 (Debian's, which sees python3-matplotlib).
inline constexpr const char* kPlotPython = "/usr/bin/python3";

struct PlotRun {
  bool ok = false;      // figures written
  int exit_code = -1;   // of the script (0 ok, 2 bad input, 3 write failure, 4 no matplotlib); -1 not run
  std::string message;  // what happened, with the script's diagnostics; how to get the figure on failure
  std::string output;   // the script's standard output and error, merged
};

// Runs the script on `result_dir`. `out_prefix` (may be empty: "<result_dir>/") is put before
// "fit.png", "fit.pdf" and "correlation.png"; `dump_series_json` (may be empty) makes the script
// also write the plotted arrays there. Never throws for a missing python3/matplotlib/script.
PlotRun run_plot_script(const std::string& result_dir, const std::string& out_prefix = "",
                        const std::string& dump_series_json = "");

// For `magrec fit`: the script started before its result exists, so that python3, numpy and
// matplotlib load (~0.4 s of the ~1.4 s the figures of the bundled example take) while the fit
// runs. The script waits for one line on its stdin (the arguments as a JSON list) and draws;
// end of input without a request makes it leave. Without python3 or the script nothing is
// started, and render() runs the script the usual way (for its message).
class PlotWarmStart {
 public:
  // A started child process: its pid (-1: none), the read end of its merged stdout and stderr, and
  // the write end of its stdin (-1 when its stdin is /dev/null). The parent's ends are close-on-exec.
  struct Process {
    int pid = -1;
    int output_fd = -1;
    int input_fd = -1;
  };

  PlotWarmStart();
  ~PlotWarmStart();  // an unused script is sent end of input and waited for (at most its imports)
  PlotWarmStart(const PlotWarmStart&) = delete;
  PlotWarmStart& operator=(const PlotWarmStart&) = delete;

  // Draws the figures of `out_dir` (once). Returns true when they were written; false with
  // `*message` (if non-null) saying why not and how to get them (`apt-get install
  // python3-matplotlib`, then `magrec plot DIR`). On success `*message` lists the files written.
  bool render(const std::string& out_dir, std::string* message);

 private:
  std::string script_;
  Process waiting_;  // the script waiting for its request (pid -1 when none)
};

// Draws trends.png of a `magrec batch` summary (sessions.csv) with the same script.
PlotRun run_trends_script(const std::string& sessions_csv, const std::string& png_path);

// True when /usr/bin/python3 exists and can import matplotlib.
bool matplotlib_available();

}  // namespace magrec
