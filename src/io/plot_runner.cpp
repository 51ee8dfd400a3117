// Running python/magrec_plot.py with /usr/bin/python3 to draw a result's figures; finding the
// script ($MAGREC_PYTHON_DIR, <exe>/../share/magrec/python, <install prefix>/share/magrec/python,
// <source>/python) and saying how to get the figures when python3 or matplotlib is missing.
#include "magrec/io/plot_runner.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <system_error>
#include <type_traits>
#include <utility>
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

using Child = PlotWarmStart::Process;
static_assert(std::is_same_v<pid_t, int>, "posix_spawn writes the pid into Process::pid");

// Starts argv[0] (an absolute path) with the given arguments, no shell involved; its stdin is a
// pipe from the parent when `with_input` is set, /dev/null otherwise.
std::optional<Child> spawn_process(const std::vector<std::string>& args, bool with_input, std::string* error) {
  int output_fds[2];
  int input_fds[2] = {-1, -1};
  if (pipe2(output_fds, O_CLOEXEC) != 0 || (with_input && pipe2(input_fds, O_CLOEXEC) != 0)) {
    *error = std::string("pipe: ") + std::strerror(errno);
    return std::nullopt;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, output_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, output_fds[1], STDERR_FILENO);
  if (with_input) posix_spawn_file_actions_adddup2(&actions, input_fds[0], STDIN_FILENO);
  else posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);

  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);

  Child child;
  const int rc = posix_spawn(&child.pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(output_fds[1]);
  if (with_input) close(input_fds[0]);
  if (rc != 0) {
    close(output_fds[0]);
    if (with_input) close(input_fds[1]);
    *error = args[0] + ": " + std::strerror(rc);
    return std::nullopt;
  }
  child.output_fd = output_fds[0];
  child.input_fd = with_input ? input_fds[1] : -1;
  return child;
}

// Closes the child's stdin (if still open), collects its output until it closes it, and waits.
ProcessResult finish_process(Child& child) {
  ProcessResult result;
  result.started = true;
  if (child.input_fd >= 0) close(child.input_fd);
  child.input_fd = -1;
  std::array<char, 4096> buffer{};
  for (;;) {
    const ssize_t n = read(child.output_fd, buffer.data(), buffer.size());
    if (n > 0) {
      result.output.append(buffer.data(), static_cast<std::size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  close(child.output_fd);
  child.output_fd = -1;
  int status = 0;
  while (waitpid(child.pid, &status, 0) < 0) {
    if (errno != EINTR) {
      result.error = std::string("waitpid: ") + std::strerror(errno);
      return result;
    }
  }
  child.pid = -1;
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  return result;
}

// Writes all of `text` to a pipe whose reader may have ended: with SIGPIPE held back in this
// thread (a dead reader is then EPIPE, and the pending signal is taken off again).
bool write_to_pipe(int fd, const std::string& text) {
  sigset_t pipe_signal, previous;
  sigemptyset(&pipe_signal);
  sigaddset(&pipe_signal, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_signal, &previous);
  bool ok = true;
  for (std::size_t done = 0; done < text.size();) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n >= 0) {
      done += static_cast<std::size_t>(n);
    } else if (errno != EINTR) {
      ok = false;
      break;
    }
  }
  if (!ok && errno == EPIPE) {
    const timespec no_wait{0, 0};
    sigtimedwait(&pipe_signal, nullptr, &no_wait);
  }
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  return ok;
}

// Runs argv[0] with the given arguments and collects its merged standard output and error.
ProcessResult run_process(const std::vector<std::string>& args) {
  std::string error;
  std::optional<Child> child = spawn_process(args, false, &error);
  if (!child) {
    ProcessResult result;
    result.error = error;
    return result;
  }
  return finish_process(*child);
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

namespace {

// The arguments after the script's path for a result directory.
std::vector<std::string> plot_arguments(const std::string& result_dir, const std::string& out_prefix,
                                        const std::string& dump_series_json) {
  std::vector<std::string> args = {result_dir};
  if (!out_prefix.empty()) {
    args.push_back("--out-prefix");
    args.push_back(out_prefix);
  }
  if (!dump_series_json.empty()) {
    args.push_back("--dump-series");
    args.push_back(dump_series_json);
  }
  return args;
}

// What a finished run of the script on `result_dir` means for the user.
PlotRun plot_run_from(const ProcessResult& r, const std::string& result_dir, const std::string& script) {
  PlotRun run;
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

// Why the script cannot be run at all, or an empty string.
std::string plot_unavailable(const std::string& result_dir, const std::string& script) {
  if (!is_executable(kPlotPython))
    return std::string("figures not drawn: ") + kPlotPython +
           " not found; install python3 and matplotlib (`apt-get install python3-matplotlib`), then run `magrec plot " +
           result_dir + "`";
  if (script.empty())
    return std::string("figures not drawn: ") + kScriptName +
           " not found (set MAGREC_PYTHON_DIR to the folder holding it, or install magrec)";
  return {};
}

}  // namespace

PlotRun run_plot_script(const std::string& result_dir, const std::string& out_prefix,
                        const std::string& dump_series_json) {
  const std::string script = plot_script_path();
  if (std::string why = plot_unavailable(result_dir, script); !why.empty()) {
    PlotRun run;
    run.message = std::move(why);
    return run;
  }
  std::vector<std::string> args = {kPlotPython, script};
  for (std::string& a : plot_arguments(result_dir, out_prefix, dump_series_json)) args.push_back(std::move(a));
  return plot_run_from(run_process(args), result_dir, script);
}

PlotWarmStart::PlotWarmStart() : script_(plot_script_path()) {
  if (!plot_unavailable("", script_).empty()) return;
  std::string error;
  if (std::optional<Child> child = spawn_process({kPlotPython, script_, "--wait-for-request"}, true, &error))
    waiting_ = *child;  // else render() runs the script the usual way and reports why it cannot
}

PlotWarmStart::~PlotWarmStart() {
  // End of its stdin without a request: the script leaves with nothing drawn.
  if (waiting_.pid >= 0) finish_process(waiting_);
}

bool PlotWarmStart::render(const std::string& out_dir, std::string* message) {
  PlotRun run;
  if (waiting_.pid < 0) {
    run = run_plot_script(out_dir);
  } else {
    Child child = std::exchange(waiting_, Child{});
    // One line of JSON: the arguments the script would have had on its command line. A path
    // that is not UTF-8 cannot be JSON: the waiting script is let go and a fresh one draws.
    std::string request;
    try {
      request = nlohmann::json(plot_arguments(out_dir, "", "")).dump() + "\n";
    } catch (const nlohmann::json::exception&) {
      finish_process(child);
      run = run_plot_script(out_dir);
    }
    if (!request.empty()) {
      write_to_pipe(child.input_fd, request);
      run = plot_run_from(finish_process(child), out_dir, script_);
    }
  }
  if (message != nullptr) *message = run.message;
  return run.ok;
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

}  // namespace magrec
