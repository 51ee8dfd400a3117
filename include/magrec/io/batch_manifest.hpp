// manifest.toml: the list of sessions of a batch (`magrec batch`, docs/design.md §4.9), and its
// reader. Schema (paths relative to the manifest's folder; unknown keys are errors):
//
//   manifest_version = 1
//   [mission]                        # optional, descriptive
//   name = "..."                     # free text
//   simulated = true                 # the sessions are simulated (truth files below)
//   [mission.truth]                  # optional: the simulated constants (lambda, mu, ..., sigma_nT)
//   [defaults.fit]                   # optional: FIT.toml's [fit] keys for every session
//   [defaults.integrator]            #   ... its [integrator] and [environment] keys
//   [[session]]
//   id = "s01"                       # unique: [A-Za-z0-9_.-]+, the session's output folder name
//   measurements = "s01/measurements.csv"
//   tle = "s01/satellite.tle"        # one element set or a catalogue (the nearest is used)
//   from = "2013-05-16T20:25:29Z"    # optional window (UTC), overrides [fit] from/to
//   to = "2013-05-16T20:55:29Z"
//   truth = "s01/truth.json"         # optional: truth of a simulated session
//   [session.fit]                    # optional per-session FIT.toml tables, over the defaults
//   fix = "p"
//
// Units: times UTC (ISO 8601), the FIT.toml keys' own units.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "magrec/io/fit_config.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

struct BatchManifestSession {
  std::string id;
  std::string measurements;  // path resolved against the manifest's folder
  std::string tle;           // path resolved against the manifest's folder
  std::optional<UtcInstant> from, to;
  std::string truth;         // empty when absent
  FitConfig config;          // [defaults.*] with the session's own tables over them, from/to applied
  int line = 0;              // line of the session's id in the manifest, for messages
};

struct BatchManifest {
  int version = 1;
  std::string name;
  bool simulated = false;
  std::vector<BatchManifestSession> sessions;
};

// Throws InputError naming the manifest, the line and the key (`sessions[3].tle`), or for a
// session's FIT tables the session and the key.
BatchManifest parse_batch_manifest(const std::string& toml_text, const std::string& source,
                                   const std::string& base_dir = ".");
BatchManifest read_batch_manifest(const std::string& path);

}  // namespace magrec
