// The manifest of `magrec batch` (docs/cli.md "magrec batch"): one entry per session with its
// measurements, its TLE (one element set or a catalogue), optionally its window, FIT.toml,
// initial file, --fix list and seed. Two forms:
//
//   manifest.toml                               manifest.csv
//   config = "fit.toml"      # every session    id,measurements,tle,from,to,config,initial,fix,seed
//   [[session]]                                 s01,s01/measurements.csv,sat.tle,,,,,,
//   id = "s01"                                  (a header row naming the columns; id,
//   measurements = "s01/measurements.csv"        measurements and tle are required, empty
//   tle = "sat.tle"                              cells mean "not given")
//   from = 2013-05-16T20:30:00Z   # optional
//   to = 2013-05-16T22:00:00Z     # optional
//   config = "s01/fit.toml"       # optional, replaces the default
//   initial = "s00/report.json"   # optional
//   fix = "lambda=1.2"            # optional, replaces the config's
//   seed = 3                      # optional
//
// Relative paths are relative to the manifest's directory. Ids must be unique and usable as a
// directory name ([A-Za-z0-9._-], not starting with a dot). Errors are InputError naming the
// manifest, the line and the key.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

struct BatchManifestEntry {
  std::string id;
  std::string measurements_path, tle_path;  // resolved against the manifest's directory
  std::optional<UtcInstant> from, to;
  std::string config_path;   // FIT.toml ("" : none)
  std::string initial_path;  // report.json / truth.json to start from ("" : the global search)
  std::string fix;           // as --fix ("" : the config's)
  std::optional<std::uint64_t> seed;
  int line = 0;  // of the entry in the manifest
};

struct BatchManifest {
  std::string source;  // the manifest's path
  std::vector<BatchManifestEntry> sessions;
};

// Reads a manifest: TOML when the name ends in .toml, CSV otherwise. Throws InputError.
BatchManifest read_batch_manifest(const std::string& path);
BatchManifest parse_batch_manifest_toml(const std::string& text, const std::string& source);
BatchManifest parse_batch_manifest_csv(const std::string& text, const std::string& source);

}  // namespace magrec
