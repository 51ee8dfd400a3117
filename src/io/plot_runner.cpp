// Running python/magrec_plot.py with /usr/bin/python3 to draw a result's figures; finding the
// script ($MAGREC_PYTHON_DIR, <exe>/../share/magrec/python, <install prefix>/share/magrec/python,
// <source>/python) and saying how to get the figures when python3 or matplotlib is missing.
#include "magrec/io/plot_runner.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#ifndef MAGREC_SOURCE_DATA_DIR
#define MAGREC_SOURCE_DATA_DIR ""
#endif
#ifndef MAGREC_INSTALL_DATA_DIR
#define MAGREC_INSTALL_DATA_DIR ""
#endif

extern char** environ;

namespace magrec {
namespace {

namespace fs = std::filesystem;

constexpr const char* kScriptName = "magrec_plot.py";

struct ProcessResult {
  bool started = false;
  int exit_code = -1;  // -1 when killed by a signal or not started
  std::string output;  // stdout and stderr merged
  std::string error;   // why it could not be started
};

// Runs argv[0] (an absolute path) with the given arguments, no shell involved, and collects its
// merged standard output and error.
ProcessResult run_process(const std::vector<std::string>& args) {
  ProcessResult result;
  int pipe_fds[2];
  if (pipe(pipe_fds) != 0) {
    result.error = std::string("pipe: ") + std::strerror(errno);
    return result;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[1]);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", 0, 0);

  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);

  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fds[1]);
  if (rc != 0) {
    close(pipe_fds[0]);
    result.error = args[0] + ": " + std::strerror(rc);
    return result;
  }
  result.started = true;
  std::array<char, 4096> buffer{};
  for (;;) {
    const ssize_t n = read(pipe_fds[0], buffer.data(), buffer.size());
    if (n > 0) {
      result.output.append(buffer.data(), static_cast<std::size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  close(pipe_fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      result.error = std::string("waitpid: ") + std::strerror(errno);
      return result;
    }
  }
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  return result;
}

bool is_executable(const char* path) { return access(path, X_OK) == 0; }

std::string how_to_get_figures(const std::string& dir) {
  return "to get the figures, install matplotlib (`apt-get install python3-matplotlib`), then run `magrec plot " + dir +
         "`";
}

std::string trim_trailing(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

std::string plot_script_path() {
  std::vector<fs::path> candidates;
  if (const char* dir = std::getenv("MAGREC_PYTHON_DIR"); dir != nullptr && *dir != '\0')
    candidates.push_back(fs::path(dir) / kScriptName);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && !exe.empty()) candidates.push_back(exe.parent_path() / ".." / "share" / "magrec" / "python" / kScriptName);
  if (const std::string install_data = MAGREC_INSTALL_DATA_DIR; !install_data.empty())
    candidates.push_back(fs::path(install_data) / "python" / kScriptName);
  if (const std::string source_data = MAGREC_SOURCE_DATA_DIR; !source_data.empty())
    candidates.push_back(fs::path(source_data).parent_path() / "python" / kScriptName);
  for (const auto& candidate : candidates) {
    if (fs::is_regular_file(candidate, ec)) return candidate.lexically_normal().string();
  }
  return {};
}

bool matplotlib_available() {
  if (!is_executable(kPlotPython)) return false;
  const ProcessResult r = run_process({kPlotPython, "-c", "import matplotlib"});
  return r.started && r.exit_code == 0;
}

PlotRun run_plot_script(const std::string& result_dir, const std::string& out_prefix,
                        const std::string& dump_series_json) {
  PlotRun run;
  if (!is_executable(kPlotPython)) {
    run.message =
        std::string("figures not drawn: ") + kPlotPython +
        " not found; install python3 and matplotlib (`apt-get install python3-matplotlib`), then run `magrec plot " +
        result_dir + "`";
    return run;
  }
  const std::string script = plot_script_path();
  if (script.empty()) {
    run.message = std::string("figures not drawn: ") + kScriptName +
                  " not found (set MAGREC_PYTHON_DIR to the folder holding it, or install magrec)";
    return run;
  }
  std::vector<std::string> args = {kPlotPython, script, result_dir};
  if (!out_prefix.empty()) {
    args.push_back("--out-prefix");
    args.push_back(out_prefix);
  }
  if (!dump_series_json.empty()) {
    args.push_back("--dump-series");
    args.push_back(dump_series_json);
  }
  const ProcessResult r = run_process(args);
  run.output = r.output;
  run.exit_code = r.exit_code;
  if (!r.started) {
    run.message = "figures not drawn: cannot run " + std::string(kPlotPython) + ": " + r.error;
    return run;
  }
  switch (r.exit_code) {
    case 0:
      run.ok = true;
      run.message = trim_trailing(r.output);
      break;
    case 4:
      run.message = "figures not drawn: matplotlib is not installed; " + how_to_get_figures(result_dir);
      break;
    default:
      run.message = "figures not drawn (" + script + " exited with code " + std::to_string(r.exit_code) +
                    "): " + trim_trailing(r.output);
      break;
  }
  return run;
}

PlotRun run_trends_script(const std::string& sessions_csv, const std::string& png_path) {
  PlotRun run;
  const std::string script = plot_script_path();
  if (!is_executable(kPlotPython) || script.empty()) {
    run.message = std::string("trends not drawn: ") +
                  (script.empty() ? std::string(kScriptName) : std::string(kPlotPython)) +
                  " not found; install python3-matplotlib (and magrec's share/ files)";
    return run;
  }
  const ProcessResult r = run_process({kPlotPython, script, "--trends", sessions_csv, png_path});
  run.output = r.output;
  run.exit_code = r.exit_code;
  run.ok = r.started && r.exit_code == 0;
  if (!run.ok)
    run.message = "trends not drawn (" + script +
                  (r.started ? " exited with code " + std::to_string(r.exit_code) : ": " + r.error) +
                  "): " + trim_trailing(r.output);
  return run;
}

bool render_figures(const std::string& out_dir, std::string* message) {
  const PlotRun run = run_plot_script(out_dir);
  if (message != nullptr) *message = run.message;
  return run.ok;
}

}  // namespace magrec
