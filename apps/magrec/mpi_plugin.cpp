// Finding and loading the MPI plugin of `magrec batch`, and calling its entry points (mpi_plugin.hpp).
#include "mpi_plugin.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>

#include <fmt/format.h>

#include "command.hpp"

namespace magrec::cli {
namespace {

// The loaded plugin's entry points (it stays loaded until the program exits).
struct LoadedMpiPlugin {
  MpiJointPredictorFunction joint_predictor = nullptr;
  MpiFinishFunction finish = nullptr;
  bool running = false;  // MPI up on this rank (rank 0) until finish_mpi()
  // The joint fit's predictor, kept for its summary until mpi_joint_summary() or finish_mpi()
  // (its destruction releases the other ranks from the joint fit).
  std::shared_ptr<JointSessionPredictor> predictor;
};

LoadedMpiPlugin& loaded_mpi_plugin() {
  static LoadedMpiPlugin plugin;
  return plugin;
}

}  // namespace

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
    LoadedMpiPlugin& plugin = loaded_mpi_plugin();
    plugin.joint_predictor = reinterpret_cast<MpiJointPredictorFunction>(dlsym(handle, kMpiJointPredictorSymbol));
    plugin.finish = reinterpret_cast<MpiFinishFunction>(dlsym(handle, kMpiFinishSymbol));
    if (run == nullptr || plugin.joint_predictor == nullptr || plugin.finish == nullptr)
      throw ExternalToolError(fmt::format("{} lacks {}, {} or {} (a plugin older than this magrec?)", path,
                                          kMpiRunBatchSymbol, kMpiJointPredictorSymbol, kMpiFinishSymbol));
    MpiBatchRun out;
    plugin.running = true;
    run(&manifest, &options, &on_done, &out);
    if (!out.error.empty()) throw ExternalToolError("MPI: " + out.error);
    if (out.rank != 0) plugin.running = false;  // the other ranks have finalised MPI already
    // The plugin stays loaded: after MPI_Finalize its libraries may still run atexit code.
    return out;
  }
  throw ExternalToolError(
      fmt::format("started by mpirun with {} ranks, but this magrec has no MPI plugin (looked for {}); rebuild with "
                  "libopenmpi-dev installed, or run without mpirun (sessions then run on --threads threads)",
                  mpi_world_size_from_environment(), tried));
}

JointPredictorFactory joint_predictor_over_mpi(const std::vector<BatchSessionResult>& results,
                                               const std::string& shared) {
  return [&results, shared](const std::vector<JointSession>& sessions) {
    LoadedMpiPlugin& plugin = loaded_mpi_plugin();
    plugin.predictor.reset();
    if (plugin.running) plugin.joint_predictor(&results, &shared, &sessions, &plugin.predictor);
    return plugin.predictor;
  };
}

std::string mpi_joint_summary() {
  LoadedMpiPlugin& plugin = loaded_mpi_plugin();
  std::string out = plugin.predictor ? plugin.predictor->summary() : std::string();
  plugin.predictor.reset();
  return out;
}

void finish_mpi() {
  LoadedMpiPlugin& plugin = loaded_mpi_plugin();
  plugin.predictor.reset();
  if (!plugin.running) return;
  plugin.running = false;
  plugin.finish();
}

}  // namespace magrec::cli
