// Output paths checked before any work, and stale figures removed (include/magrec/io/output_paths.hpp).
#include "magrec/io/output_paths.hpp"

#include <filesystem>
#include <fstream>
#include <system_error>

#include <fmt/format.h>
#include <unistd.h>

#include "magrec/core/error.hpp"
#include "magrec/core/text.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

// Creates and removes a probe file in `dir`; false when that fails.
bool can_create_file_in(const fs::path& dir) {
  const fs::path probe = dir / fmt::format(".magrec-write-probe-{}", static_cast<long>(::getpid()));
  {
    std::ofstream out(probe, std::ios::binary);
    if (!out) return false;
  }
  std::error_code ec;
  fs::remove(probe, ec);
  return true;
}

}  // namespace

void prepare_output_directory(const std::string& dir, std::string_view option) {
  const InputLocation where{"", 0, std::string(option)};
  std::error_code ec;
  const fs::path p(dir);
  if (fs::exists(p, ec) && !fs::is_directory(p, ec))
    throw InputError(where, fmt::format("{} is a file, not a directory", quoted_text(dir, 200)));
  fs::create_directories(p, ec);
  if (ec)
    throw InputError(where, fmt::format("cannot create the directory {}: {}", quoted_text(dir, 200), ec.message()));
  if (!can_create_file_in(p))
    throw InputError(where,
                     fmt::format("cannot write into the directory {} (permission denied)", quoted_text(dir, 200)));
}

void check_output_file(const std::string& path, std::string_view option) {
  const InputLocation where{"", 0, std::string(option)};
  std::error_code ec;
  const fs::path p(path);
  if (path.empty()) throw InputError(where, "empty file name");
  if (fs::is_directory(p, ec))
    throw InputError(where, fmt::format("{} is a directory, not a file", quoted_text(path, 200)));
  const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (fs::exists(parent, ec) && !fs::is_directory(parent, ec))
    throw InputError(where, fmt::format("{}: {} is a file, not a directory", quoted_text(path, 200),
                                        quoted_text(parent.string(), 200)));
  fs::create_directories(parent, ec);
  if (ec)
    throw InputError(where, fmt::format("cannot create the directory of {}: {}", quoted_text(path, 200), ec.message()));
  if (!can_create_file_in(parent))
    throw InputError(where, fmt::format("cannot write {}: the directory {} is not writable", quoted_text(path, 200),
                                        quoted_text(parent.string(), 200)));
}

const std::vector<std::string>& fit_figure_names() {
  static const std::vector<std::string> names = {"fit.png", "fit.pdf", "correlation.png"};
  return names;
}

std::vector<std::string> remove_stale_figures(const std::string& dir) {
  std::vector<std::string> removed;
  for (const std::string& name : fit_figure_names()) {
    std::error_code ec;
    if (fs::remove(fs::path(dir) / name, ec)) removed.push_back(name);
  }
  return removed;
}

}  // namespace magrec
