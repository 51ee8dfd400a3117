// `magrec batch MANIFEST`: every session of a manifest fitted (pipeline/batch.hpp) on threads, or
// over MPI ranks when started by mpirun (mpi_plugin.hpp), a summary table sessions.csv and
// trends.png, and with --joint the joint fit (its sessions' integrations over the ranks too under
// mpirun; rank 0 finalises MPI only after it). Exit codes: 0 every session good, 2 bad manifest or
// options, 4 at least one session not good (sessions.csv says which and why), 130 stopped by
// Ctrl-C (the sessions finished so far are complete; a rerun resumes).
#include <atomic>
#include <csignal>
#include <filesystem>
#include <functional>
#include <memory>

#include <fmt/format.h>

#include "command.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/io/output_paths.hpp"
#include "magrec/io/plot_runner.hpp"
#include "magrec/pipeline/batch.hpp"
#include "magrec/pipeline/batch_joint.hpp"
#include "mpi_plugin.hpp"

namespace magrec::cli {
namespace {

struct BatchArgs {
  std::string manifest, out = "magrec-batch", fix, joint;
  int threads = 2;
  bool chain = false, no_plot = false;
  double chain_max_gap_s = 86400.0;
};

volatile std::sig_atomic_t batch_interrupts = 0;

extern "C" void on_batch_interrupt(int) {
  batch_interrupts = batch_interrupts + 1;
  if (batch_interrupts > 1) {  // a second Ctrl-C: stop now (completed sessions stay complete)
    std::signal(SIGINT, SIG_DFL);
    std::raise(SIGINT);
  }
}

void run_batch_command(const BatchArgs& a) {
  const BatchManifest manifest = read_batch_manifest(a.manifest);
  if (!a.fix.empty()) FixedParameters::parse(a.fix);  // bad names are bad input before any work
  if (!a.joint.empty()) parse_shared_parameters(a.joint, "--joint");
  prepare_output_directory(a.out, "--out");
  BatchOptions options;
  options.out_dir = a.out;
  options.threads = a.threads;
  options.chain = a.chain;
  options.chain_max_gap_s = a.chain_max_gap_s;
  options.figures = !a.no_plot;
  options.fix = a.fix;
  options.stop_requested = [] { return batch_interrupts > 0; };
  const int ranks = mpi_world_size_from_environment();
  // Under mpirun only rank 0 prints; the rank is known once MPI is up, so until then all are quiet.
  bool quiet = global_options().quiet || ranks > 1;
  if (!quiet)
    fmt::print("magrec batch: {} sessions from {} on {} thread{}{}\n", manifest.sessions.size(), a.manifest, a.threads,
               a.threads == 1 ? "" : "s", a.chain ? " (chained, one session at a time)" : "");
  std::signal(SIGINT, on_batch_interrupt);
  std::size_t done = 0;
  const std::function<void(const BatchSessionResult&)> on_done = [&](const BatchSessionResult& r) {
    ++done;
    if (quiet) return;
    const double sigma = r.report.is_object() ? r.report.value("sigma_nT", 0.0) : 0.0;
    fmt::print("  [{}/{}] {:<16} exit {}  {}{}  {}\n", done, manifest.sessions.size(), r.id, r.exit_code,
               r.report.is_object() ? fmt::format("sigma {:.1f} nT  ", sigma) : std::string(),
               r.resumed ? "(kept from an earlier run)" : fmt::format("{:.1f} s", r.wall_s),
               r.error.empty() ? r.start : r.error);
    std::fflush(stdout);
  };
  std::vector<BatchSessionResult> results;
  MpiFinishGuard mpi_finish;  // rank 0 releases the other ranks however this ends
  if (ranks > 1) {
    if (!global_options().quiet && mpi_rank_from_environment() == 0)
      fmt::print("magrec batch: {} sessions from {} over {} MPI ranks (rank 0 hands them out){}\n",
                 manifest.sessions.size(), a.manifest, ranks, a.chain ? "; --chain: rank 0 fits them in order" : "");
    quiet = global_options().quiet;  // printing happens on rank 0 only (on_done runs there)
    MpiBatchRun run = run_batch_over_mpi(manifest, options, on_done);
    if (run.rank != 0) return;  // the workers' sessions are in rank 0's summary
    results = std::move(run.results);
  } else {
    results = run_batch(manifest, options, on_done);
  }
  std::signal(SIGINT, SIG_DFL);
  const std::string csv = (std::filesystem::path(a.out) / "sessions.csv").string();
  write_file_atomically(csv, format_sessions_csv(results));
  std::size_t good = 0;
  for (const BatchSessionResult& r : results) good += r.exit_code == 0 ? 1 : 0;
  if (!a.no_plot) {
    const PlotRun trends = run_trends_script(csv, (std::filesystem::path(a.out) / "trends.png").string());
    if (!trends.ok && !quiet) fmt::print(stderr, "magrec: note: {}\n", trends.message);
  }
  if (!quiet) fmt::print("  wrote {} ({} of {} sessions good)\n", csv, good, results.size());
  if (!a.joint.empty() && batch_interrupts == 0) {
    const BatchJointFit joint =
        run_batch_joint_fit(manifest, results, options, a.joint,
                            ranks > 1 ? joint_predictor_over_mpi(results, a.joint) : JointPredictorFactory());
    if (const std::string over_mpi = mpi_joint_summary(); !over_mpi.empty() && !quiet)
      fmt::print("  joint fit: {}\n", over_mpi);
    const std::string path = (std::filesystem::path(a.out) / "joint.json").string();
    write_file_atomically(path, batch_joint_to_json(joint).dump(1) + "\n");
    if (!quiet) {
      const JointFitResult& r = joint.result;
      fmt::print("  joint fit of {} sessions: sigma {:.1f} nT, {} after {} iterations; sessions {} (p = {:.3g})\n",
                 joint.ids.size(), r.sigma_nT, r.converged ? "converged" : "NOT converged", r.iterations,
                 joint.consistency.suspect ? "DISAGREE" : "agree", joint.consistency.p_value);
      for (std::size_t k = 0; k < r.shared_names.size(); ++k)
        fmt::print("    {:<8} {:>14.8g} +- {:.3g} {}\n", r.shared_names[k],
                   r.shared_value[static_cast<Eigen::Index>(k)], r.shared_sigma[static_cast<Eigen::Index>(k)],
                   fit_parameter_units()[static_cast<std::size_t>(r.shared_indices[k])]);
      for (std::size_t e = 0; e < r.calibration_names.size(); ++e)
        fmt::print("    {:<8} {:>14.8g} +- {:.3g} (shared {} calibration)\n", r.calibration_names[e],
                   r.calibration_value[static_cast<Eigen::Index>(e)], r.calibration_sigma[static_cast<Eigen::Index>(e)],
                   calibration_name(r.shared_calibration));
      for (const std::string& w : joint.warnings) fmt::print(stderr, "magrec: warning: {}\n", w);
      fmt::print("  wrote {}\n", path);
    }
    if (!joint.result.converged)
      throw FitNotConverged("the joint fit did not converge; joint.json written with \"converged\": false");
    if (joint.consistency.suspect)
      throw FitSuspect("the joint fit is suspect (joint.json \"verdict\": \"suspect\"): " + joint.consistency.reason);
  }
  if (batch_interrupts > 0)
    throw Interrupted(fmt::format("interrupted: {} of {} sessions done; run the same command again to do the rest",
                                  done, results.size()));
  if (good < results.size())
    throw FitSuspect(fmt::format("{} of {} sessions are not good (suspect, not converged or failed): see {}",
                                 results.size() - good, results.size(), csv));
}

void setup_batch(CLI::App& app) {
  auto a = std::make_shared<BatchArgs>();
  CLI::App* cmd = app.add_subcommand("batch", "Fit every session of a manifest, in parallel, with a summary table");
  cmd->add_option("manifest", a->manifest,
                  "Manifest: TOML ([[session]] id, measurements, tle, ...) or CSV (docs/cli.md)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Output directory: one directory per session, sessions.csv, trends.png")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Sessions fitted at once (with --chain: threads of each global search)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_flag("--chain", a->chain,
                "Start each session from the previous good one (in manifest order) when the gap allows");
  cmd->add_option("--chain-max-gap", a->chain_max_gap_s,
                  "Largest gap [s] across which --chain carries a state (at most 3 days)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3.0 * 86400.0));
  cmd->add_option("--fix", a->fix,
                  "Hold parameters fixed in every session (as magrec fit --fix; a session's own fix wins)");
  cmd->add_option(
      "--joint", a->joint,
      "Also fit the good sessions jointly with these shared (of lambda,mu,gamma,alpha,beta,p1,p2,p3 and calibration, "
      "e.g. lambda,mu,gamma,alpha,beta): joint.json, exit 4 if the sessions disagree");
  cmd->add_flag("--no-plot", a->no_plot, "Do not draw the sessions' figures nor trends.png");
  cmd->footer(
      "Examples:\n"
      "  magrec batch examples/mission/manifest.toml --out mission-out\n"
      "  magrec batch sessions.csv --out out --threads 2 --chain\n"
      "  magrec batch examples/mission/manifest.toml --out mission-out --joint lambda,mu,gamma,alpha,beta\n"
      "A rerun with the same manifest and --out skips the sessions already complete and redoes the rest.\n"
      "Exit codes: 0 every session good, 2 bad manifest or options, 4 some session not good (sessions.csv),\n"
      "  130 interrupted by Ctrl-C (completed sessions are kept; rerun to resume).");
  cmd->callback([a] { run_batch_command(*a); });
}

}  // namespace

MAGREC_COMMAND(45, setup_batch);

}  // namespace magrec::cli
