// Search for shipped data files: $MAGREC_DATA_DIR, <exe>/../share/magrec, the install prefix's
// share/magrec, the source data/ folder.
#include "magrec/core/data_path.hpp"

#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <vector>

#include "magrec/core/error.hpp"

#ifndef MAGREC_SOURCE_DATA_DIR
#define MAGREC_SOURCE_DATA_DIR ""
#endif
#ifndef MAGREC_INSTALL_DATA_DIR
#define MAGREC_INSTALL_DATA_DIR ""
#endif

namespace magrec {

std::string data_file(const std::string& name) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* dir = std::getenv("MAGREC_DATA_DIR"); dir != nullptr && *dir != '\0')
    candidates.push_back(fs::path(dir) / name);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && !exe.empty()) candidates.push_back(exe.parent_path() / ".." / "share" / "magrec" / name);
  if (const std::string install_dir = MAGREC_INSTALL_DATA_DIR; !install_dir.empty())
    candidates.push_back(fs::path(install_dir) / name);
  if (const std::string source_dir = MAGREC_SOURCE_DATA_DIR; !source_dir.empty())
    candidates.push_back(fs::path(source_dir) / name);

  std::string tried;
  for (const auto& candidate : candidates) {
    if (fs::is_regular_file(candidate, ec)) return candidate.lexically_normal().string();
    tried += (tried.empty() ? "" : ", ") + candidate.lexically_normal().string();
  }
  throw InputError(InputLocation{name, 0, ""},
                   "data file not found (set MAGREC_DATA_DIR); tried: " + (tried.empty() ? "nothing" : tried));
}

}  // namespace magrec
