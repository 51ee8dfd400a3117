// Finding and loading the MPI plugin of `magrec batch` (mpi_plugin.hpp).
#include "mpi_plugin.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>

#include <fmt/format.h>

#include "command.hpp"

namespace magrec::cli {

int mpi_world_size_from_environment() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS"}) {
    if (const char* v = std::getenv(name); v != nullptr && *v != '\0') {
      const int size = std::atoi(v);
      if (size > 0) return size;
    }
  }
  return 1;
}

int mpi_rank_from_environment() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"})
    if (const char* v = std::getenv(name); v != nullptr && *v != '\0') return std::atoi(v);
  return 0;
}

MpiBatchRun run_batch_over_mpi(const BatchManifest& manifest, const BatchOptions& options,
                               const std::function<void(const BatchSessionResult&)>& on_done) {
  namespace fs = std::filesystem;
  std::vector<std::string> candidates;
  std::error_code ec;
  if (const char* p = std::getenv("MAGREC_MPI_PLUGIN"); p != nullptr && *p != '\0') {
    candidates.emplace_back(p);  // only this one
  } else if (const fs::path exe = fs::read_symlink("/proc/self/exe", ec); !ec) {
    candidates.push_back((exe.parent_path() / "libmagrec_mpi.so").string());                            // build tree
    candidates.push_back((exe.parent_path() / ".." / "lib" / "magrec" / "libmagrec_mpi.so").string());  // installed
  }
  std::string tried;
  for (const std::string& path : candidates) {
    if (!fs::is_regular_file(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path;
      continue;
    }
    // RTLD_GLOBAL: Open MPI loads its own components with dlopen and needs libmpi's symbols global.
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (handle == nullptr) throw ExternalToolError(fmt::format("cannot load the MPI plugin {}: {}", path, dlerror()));
    const auto run = reinterpret_cast<MpiRunBatchFunction>(dlsym(handle, kMpiRunBatchSymbol));
    if (run == nullptr) throw ExternalToolError(fmt::format("{} has no {}", path, kMpiRunBatchSymbol));
    MpiBatchRun out;
    run(&manifest, &options, &on_done, &out);
    if (!out.error.empty()) throw ExternalToolError("MPI: " + out.error);
    return out;  // the plugin stays loaded: MPI is finalised, its libraries may still run atexit code
  }
  throw ExternalToolError(
      fmt::format("started by mpirun with {} ranks, but this magrec has no MPI plugin (looked for {}); rebuild with "
                  "libopenmpi-dev installed, or run without mpirun (sessions then run on --threads threads)",
                  mpi_world_size_from_environment(), tried));
}

}  // namespace magrec::cli
