// run_batch() and sessions.csv (pipeline/batch.hpp).
#include "magrec/pipeline/batch.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include <fmt/format.h>

#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/plot_runner.hpp"
#include "magrec/pipeline/session_fit.hpp"
#include "magrec/version.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

// FNV-1a, 64 bits: a change detector for resumption (not a cryptographic hash).
class BatchFingerprint {
 public:
  void add(std::string_view bytes) {
    for (const char c : bytes) hash_ = (hash_ ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
    hash_ = (hash_ ^ 0xffU) * 1099511628211ULL;  // a separator, so that ("ab","c") differs from ("a","bc")
  }
  void add_file(const std::string& path, std::string_view what) {
    add(path.empty() ? std::string() : read_file_text(path, what));
  }
  std::string hex() const { return fmt::format("{:016x}", hash_); }

 private:
  std::uint64_t hash_ = 14695981039346656037ULL;
};

struct PlannedSession {
  const BatchManifestEntry* entry = nullptr;
  std::string initial_path;  // the manifest's ("" : the global search)
  std::string start;
  // With `chain`: the previous session's good report, used when the gap allows.
  std::string chain_report_path, chain_id;
  std::optional<UtcInstant> chain_tN;
};

// A session started as the manifest says (its initial file, or the global search).
PlannedSession plan_for(const BatchManifestEntry& e) {
  PlannedSession plan;
  plan.entry = &e;
  plan.initial_path = e.initial_path;
  plan.start = e.initial_path.empty() ? "global search" : "initial file " + e.initial_path;
  return plan;
}

std::string fingerprint_of(const BatchManifestEntry& e, const std::string& initial_path, const BatchOptions& options) {
  BatchFingerprint f;
  f.add(kVersionString);
  f.add_file(e.measurements_path, "measurements file");
  f.add_file(e.tle_path, "TLE file");
  f.add_file(e.config_path, "fit configuration");
  f.add_file(initial_path, "initial file");
  f.add(e.fix.empty() ? options.fix : e.fix);
  f.add(e.seed ? std::to_string(*e.seed) : "");
  f.add(e.from ? e.from->iso8601(6) : "");
  f.add(e.to ? e.to->iso8601(6) : "");
  f.add(options.figures ? "figures" : "");
  return f.hex();
}

// The earlier run's result when it is complete and made from the same inputs.
std::optional<BatchSessionResult> resumable(const fs::path& dir, const std::string& fingerprint) {
  std::error_code ec;
  if (!fs::is_regular_file(dir / "status.json", ec)) return std::nullopt;
  try {
    const nlohmann::json status = nlohmann::json::parse(read_file_text((dir / "status.json").string(), "status file"));
    if (status.value("fingerprint", "") != fingerprint) return std::nullopt;
    const int code = status.at("exit_code").get<int>();
    if (code != 0 && code != 1 && code != 4) return std::nullopt;  // failures are redone
    if (!fs::is_regular_file(dir / "motion.csv", ec)) return std::nullopt;
    BatchSessionResult r;
    r.id = status.at("id").get<std::string>();
    r.exit_code = code;
    r.error = status.value("error", "");
    r.start = status.value("start", "");
    r.wall_s = status.value("wall_s", 0.0);
    r.resumed = true;
    r.report = nlohmann::json::parse(read_file_text((dir / "report.json").string(), "report"));
    return r;
  } catch (const std::exception&) {
    return std::nullopt;  // unreadable: redo
  }
}

// Replaces `target` by the complete directory `partial` (the old one removed after the rename).
void publish_session_directory(const fs::path& partial, const fs::path& target) {
  std::error_code ec;
  const fs::path old = target.parent_path() / ("." + target.filename().string() + ".old");
  fs::remove_all(old, ec);
  if (fs::exists(target, ec)) fs::rename(target, old);
  fs::rename(partial, target);
  fs::remove_all(old, ec);
}

// One session: fit, outputs into OUT/.<id>.partial, status.json, renamed into place.
BatchSessionResult fit_one_session(const PlannedSession& plan, const BatchOptions& options, int search_threads) {
  const BatchManifestEntry& e = *plan.entry;
  const auto started = std::chrono::steady_clock::now();
  const fs::path target = fs::path(options.out_dir) / e.id;
  const fs::path partial = fs::path(options.out_dir) / ("." + e.id + ".partial");
  BatchSessionResult r;
  r.id = e.id;
  r.start = plan.start;
  std::string fingerprint;
  std::error_code ec;
  fs::remove_all(partial, ec);
  try {
    fingerprint = fingerprint_of(e, plan.initial_path.empty() ? plan.chain_report_path : plan.initial_path, options);
    if (auto earlier = resumable(target, fingerprint)) return *earlier;
    fs::create_directories(partial);
    SessionFitOptions fit_options;
    fit_options.config = batch_session_config(e, options, search_threads);
    fit_options.fix_source =
        !e.fix.empty() ? e.id + " fix" : (!options.fix.empty() ? "--fix" : e.config_path + " [fit.fix]");
    fit_options.initial_path = plan.initial_path;
    fit_options.config_path = e.config_path;
    const Session session = Session::from_files(e.measurements_path, e.tle_path, fit_options.config);
    bool chained = false;
    if (plan.chain_tN) {
      const double gap_s = session.t1().seconds_since(*plan.chain_tN);
      if (gap_s >= 0.0 && gap_s <= options.chain_max_gap_s) {
        fit_options.initial_path = plan.chain_report_path;
        r.start = fmt::format("chained from {} (gap {:.0f} s)", plan.chain_id, gap_s);
        chained = true;
      }
    }
    SessionFit fit = fit_session(session, fit_options);
    if (chained && (fit.reconstruction.diagnostics.suspect || !fit.reconstruction.fit.converged)) {
      fit_options.initial_path.clear();  // the chained start did not hold: search instead
      fit = fit_session(session, fit_options);
      r.start += ", then global search (the chained start was " +
                 std::string(fit.reconstruction.fit.converged ? "suspect" : "not converged") + ")";
    }
    r.report =
        write_session_outputs(session, fit, fit_options, SessionOutputOptions{partial.string(), std::nullopt, "", {}});
    const Reconstruction& rec = fit.reconstruction;
    r.exit_code = !rec.fit.converged ? 1 : (rec.diagnostics.suspect ? 4 : 0);
    if (r.exit_code == 1) r.error = "the fit did not converge (" + rec.fit.termination + ")";
    if (r.exit_code == 4) r.error = "suspect: " + rec.diagnostics.reason;
    if (options.figures) {
      const PlotRun plot = run_plot_script(partial.string());
      if (!plot.ok) r.error += (r.error.empty() ? "" : "; ") + plot.message;
    }
  } catch (const InputError& err) {
    r.exit_code = 2;
    r.error = err.what();
  } catch (const std::exception& err) {
    r.exit_code = 3;
    r.error = err.what();
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  try {
    fs::create_directories(partial);
    const nlohmann::json status = {{"id", r.id},
                                   {"exit_code", r.exit_code},
                                   {"error", r.error},
                                   {"start", r.start},
                                   {"wall_s", r.wall_s},
                                   {"fingerprint", fingerprint},
                                   {"magrec_version", kVersionString}};
    write_file_atomically((partial / "status.json").string(), status.dump(1) + "\n");
    publish_session_directory(partial, target);
  } catch (const std::exception& err) {
    r.exit_code = 3;
    r.error += std::string(r.error.empty() ? "" : "; ") + "cannot write the session's directory: " + err.what();
  }
  return r;
}

}  // namespace

std::vector<BatchSessionResult> run_batch(const BatchManifest& manifest, const BatchOptions& options,
                                          const std::function<void(const BatchSessionResult&)>& on_done) {
  fs::create_directories(options.out_dir);
  const std::size_t n = manifest.sessions.size();
  std::vector<BatchSessionResult> results(n);
  for (std::size_t k = 0; k < n; ++k) {
    results[k].id = manifest.sessions[k].id;
    results[k].error = "not run: the batch was interrupted";
  }
  std::mutex done_mutex;
  const auto finish = [&](std::size_t k, BatchSessionResult r) {
    std::lock_guard<std::mutex> lock(done_mutex);
    results[k] = std::move(r);
    if (on_done) on_done(results[k]);
  };
  const auto stop = [&] { return options.stop_requested && options.stop_requested(); };

  if (options.chain) {
    for (std::size_t k = 0; k < n && !stop(); ++k) {
      PlannedSession plan = plan_for(manifest.sessions[k]);
      const BatchSessionResult* previous = k > 0 ? &results[k - 1] : nullptr;
      if (previous != nullptr && plan.initial_path.empty() && previous->exit_code == 0 &&
          previous->report.is_object()) {
        plan.chain_report_path = (fs::path(options.out_dir) / previous->id / "report.json").string();
        plan.chain_id = previous->id;
        plan.chain_tN = UtcInstant::parse(previous->report.at("tN").get<std::string>());
      }
      finish(k, fit_one_session(plan, options, std::max(1, options.threads)));
    }
    return results;
  }

  const std::vector<std::size_t> order = batch_order_longest_first(manifest);
  std::atomic<std::size_t> next{0};
  const auto worker = [&] {
    for (;;) {
      if (stop()) return;
      const std::size_t i = next.fetch_add(1);
      if (i >= n) return;
      finish(order[i], run_batch_session(manifest, order[i], options, 1));
    }
  };
  const int workers = std::clamp(options.threads, 1, static_cast<int>(std::max<std::size_t>(n, 1)));
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return results;
}

FitConfig batch_session_config(const BatchManifestEntry& e, const BatchOptions& options, int search_threads) {
  FitConfig config;
  if (!e.config_path.empty()) config = read_fit_config(e.config_path);
  const std::string& fix = !e.fix.empty() ? e.fix : options.fix;
  if (!fix.empty()) config.options.fixed = FixedParameters::parse(fix, e.fix.empty() ? "--fix" : "manifest fix");
  if (e.seed) config.seed = *e.seed;
  if (e.from) config.from = e.from;
  if (e.to) config.to = e.to;
  config.threads = search_threads;  // the results do not depend on it
  return config;
}

std::vector<std::size_t> batch_order_longest_first(const BatchManifest& manifest) {
  // Longest sessions first (by the size of their measurements file), so that the last one to
  // finish is a short one.
  const std::size_t n = manifest.sessions.size();
  std::vector<std::size_t> order(n);
  std::vector<std::uintmax_t> size(n, 0);
  for (std::size_t k = 0; k < n; ++k) {
    order[k] = k;
    std::error_code ec;
    size[k] = fs::file_size(manifest.sessions[k].measurements_path, ec);
    if (ec) size[k] = 0;
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return size[a] > size[b]; });
  return order;
}

BatchSessionResult run_batch_session(const BatchManifest& manifest, std::size_t index, const BatchOptions& options,
                                     int search_threads) {
  return fit_one_session(plan_for(manifest.sessions.at(index)), options, search_threads);
}

nlohmann::json batch_result_to_json(const BatchSessionResult& r) {
  return {{"id", r.id},         {"exit_code", r.exit_code}, {"error", r.error},  {"start", r.start},
          {"wall_s", r.wall_s}, {"resumed", r.resumed},     {"report", r.report}};
}

BatchSessionResult batch_result_from_json(const nlohmann::json& j) {
  BatchSessionResult r;
  r.id = j.at("id").get<std::string>();
  r.exit_code = j.at("exit_code").get<int>();
  r.error = j.at("error").get<std::string>();
  r.start = j.at("start").get<std::string>();
  r.wall_s = j.at("wall_s").get<double>();
  r.resumed = j.at("resumed").get<bool>();
  r.report = j.at("report");
  return r;
}

std::string format_sessions_csv(const std::vector<BatchSessionResult>& results) {
  static const std::array<std::pair<const char*, const char*>, 8> kColumns = {{{"lambda", "lambda"},
                                                                               {"mu", "mu"},
                                                                               {"gamma", "gamma_rad"},
                                                                               {"alpha", "alpha_rad"},
                                                                               {"beta", "beta_rad"},
                                                                               {"p1", "p1"},
                                                                               {"p2", "p2"},
                                                                               {"p3", "p3"}}};
  const auto quoted = [](const std::string& s) {
    std::string q = "\"";
    for (const char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
    return q + "\"";
  };
  const auto number = [](const nlohmann::json& v) {
    return v.is_number() ? fmt::format("{:.10g}", v.get<double>()) : std::string();
  };
  std::string out = "id,t1,span_s,N";
  for (const auto& [name, column] : kColumns) {
    const std::string c(column);
    const std::size_t unit = c.find('_');
    out += "," + c + "," + (unit == std::string::npos ? c + "_sigma" : c.substr(0, unit) + "_sigma" + c.substr(unit));
  }
  out += ",sigma_nT,noise_nT,verdict,exit_code,start,wall_s,error\n";
  for (const BatchSessionResult& r : results) {
    const nlohmann::json& j = r.report;
    std::string row = r.id;
    if (j.is_object()) {
      const UtcInstant t1 = UtcInstant::parse(j.at("t1").get<std::string>());
      const UtcInstant tN = UtcInstant::parse(j.at("tN").get<std::string>());
      row += "," + j.at("t1").get<std::string>() + "," + fmt::format("{:.3f}", tN.seconds_since(t1)) + "," +
             std::to_string(j.at("N").get<int>());
      for (const auto& [name, column] : kColumns) {
        const nlohmann::json p = j.at("parameters").value(name, nlohmann::json());
        row += "," + (p.is_object() ? number(p.value("value", nlohmann::json())) : std::string()) + "," +
               (p.is_object() ? number(p.value("sigma", nlohmann::json())) : std::string());
      }
      const nlohmann::json d = j.value("diagnostics", nlohmann::json::object());
      const nlohmann::json noise = d.is_object() ? d.value("noise_nT", nlohmann::json::object()) : nlohmann::json();
      row += "," + number(j.at("sigma_nT")) + "," +
             (noise.is_object() ? number(noise.value("value", nlohmann::json())) : "") + "," +
             (d.is_object() ? d.value("verdict", std::string()) : std::string());
    } else {
      row += ",,,";
      for (std::size_t c = 0; c < kColumns.size(); ++c) row += ",,";
      row += ",,,";
    }
    row += "," + std::to_string(r.exit_code) + "," + quoted(r.start) + "," + fmt::format("{:.2f}", r.wall_s) + "," +
           quoted(r.error) + "\n";
    out += row;
  }
  return out;
}

}  // namespace magrec
