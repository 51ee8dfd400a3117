// The bindings' view of a session and of a fit request, and the two calls that turn them into a
// checked session and a FitOutcome (session_bridge.cpp). session.cpp converts the Python
// arguments into these plain C++ structs; nothing here touches Python, so both calls run without
// the GIL. Units: nT (device frame D), UTC instants, seconds since t1.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "magrec/estimate/reconstruct.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/orbit/tle.hpp"
#include "result.hpp"

namespace magrec::python {

// What the user gave: the measurements (read from a file, or built from arrays), the element
// sets, the interval and the options of a FIT.toml.
struct SessionInputs {
  MeasurementSeries all;  // every row; `source` names the file (or "<arrays>")
  std::vector<Tle> sets;
  std::string tle_source;  // the TLE file, or "<tle>"
  bool read_tle_source = false;  // read `sets` from the file tle_source (after the measurement checks, as the CLI)
  FitConfig config;        // a FIT.toml's options (defaults without one); from/to already merged in
};

// A session that passed every check of `magrec fit` before the fit.
struct CheckedSession {
  SessionInputs inputs;
  IndexRange range;           // of the rows in [from, to]
  MeasurementSeries selected; // those rows
  std::vector<double> t_s;    // seconds since the first selected row
  Tle tle;                    // the set nearest the middle of the session
  double tle_age_days = 0.0;
  std::shared_ptr<const IgrfModel> field;  // a custom coefficient table (null: the bundled IGRF-14)
  std::shared_ptr<const SessionEnvironment> environment;
  std::vector<std::string> warnings;       // for report.json, in the CLI's order
};

// A fit request: the options of `magrec fit` that are not about the session.
struct FitRequest {
  std::string fix;  // "--fix" text; empty: the config's list
  std::optional<std::string> calibration, robust;
  std::optional<double> robust_scale_nT, search_budget_s;
  std::optional<std::uint64_t> seed;
  std::optional<int> search_rounds, max_iterations, threads;
  bool keep_outliers = false, bias_drift = false;
  // A report.json / truth.json to start from: its text and its name for messages.
  std::optional<std::string> initial_text;
  std::string initial_source;
};

CheckedSession check_session(SessionInputs inputs);
std::shared_ptr<FitOutcome> fit_session(const CheckedSession& session, const FitRequest& request);

}  // namespace magrec::python
