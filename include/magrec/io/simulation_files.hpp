// The files of simulated data: one session's folder (measurements.csv, satellite.tle, truth.json;
// docs/design.md §4.5), as `magrec simulate` writes it, and a simulated mission's folder (one such
// sub-folder per session plus the manifest.toml of `magrec batch`, §4.9). Every file is written atomically.
// Units: those of the formats (nT in the device frame, rad, rad/s, seed units for p, UTC).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/mission.hpp"
#include "magrec/simulate/session_case.hpp"
#include "magrec/simulate/simulate_session.hpp"

namespace magrec {

// truth.json: report.json's `parameters` and `initial_state` objects with the true values, plus
// sigma_nT, bias_nT, calibration, seed, the TLE and the true states at every sample.
nlohmann::json simulation_truth_json(const SessionCase& c, const Tle& tle, const SimulatedSession& s);

// The element set as a TLE file's text (title line when it has a name).
std::string tle_file_text(const Tle& tle);

// Writes DIR/measurements.csv, DIR/satellite.tle and DIR/truth.json (DIR created if missing).
void write_simulated_session(const std::string& dir, const SessionCase& c, const Tle& tle, const SimulatedSession& s);

// Writes every session into DIR/<id>/ and DIR/manifest.toml (io/batch_manifest.hpp) naming them
// (paths relative to DIR) with each session's window [t1, tN]; the mission's constants and where
// the truth is are its comments. Returns the manifest's path.
std::string write_simulated_mission(const std::string& dir, const MissionCase& mission,
                                    const std::vector<SimulatedMissionSession>& sessions);

}  // namespace magrec
