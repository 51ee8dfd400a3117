// Two-line element sets: the data type, the parser, and selection of the set nearest a time.
//
// Units are those of the TLE format itself (degrees, revolutions per day, Earth radii⁻¹ for
// B*); SGP4 converts them. Every malformed input is an InputError naming file, line and the
// column field (`line 1 columns 69 (checksum): bad checksum: expected 2, found 7`).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

struct Tle {
  std::string name;                  // from the optional title line ("0 " prefix removed), else empty
  std::string catalog_number;        // columns 3-7 as written (Alpha-5 allowed, e.g. "A0001")
  long satnum = 0;                   // numeric catalogue number (Alpha-5 decoded: A0001 -> 100001)
  char classification = 'U';
  std::string international_designator;  // columns 10-17, trimmed
  int epoch_year = 0;                // four-digit year (57-99 -> 19xx, 00-56 -> 20xx)
  double epoch_day = 0.0;            // day of year with fraction, as written (1.0 = 1 Jan 00:00)
  UtcInstant epoch;                  // the same epoch, exact to the nanosecond
  double ndot_rev_per_day2 = 0.0;    // first time derivative of mean motion / 2  [rev/day²]
  double nddot_rev_per_day3 = 0.0;   // second time derivative of mean motion / 6 [rev/day³]
  double bstar_per_earth_radius = 0.0;  // B* drag term [1/Earth radii]
  int ephemeris_type = 0;
  int element_set_number = 0;
  double inclination_deg = 0.0;
  double raan_deg = 0.0;             // right ascension of the ascending node
  double eccentricity = 0.0;
  double arg_perigee_deg = 0.0;
  double mean_anomaly_deg = 0.0;
  double mean_motion_rev_per_day = 0.0;
  long revolution_number = 0;
  std::string line1, line2;          // the two element lines as read (trailing whitespace removed)
  std::string source;                // file name or label, for messages
  int line_number = 0;               // 1-based line of `line1` in `source`
};

// Parses one set from its two element lines. `first_line_number` is the line of `line1` in
// `source`. Throws InputError.
Tle parse_tle(std::string_view line1, std::string_view line2, std::string_view source = "<string>",
              int first_line_number = 1, std::string_view name = {});

// Parses every set in a text: 2-line and 3-line (title line) sets, blank lines and lines starting
// with '#' between sets allowed. An empty text or one with no set is an error.
std::vector<Tle> parse_tle_text(std::string_view text, std::string_view source = "<string>");
// Reads and parses a file (throws InputError if it cannot be read).
std::vector<Tle> read_tle_file(const std::string& path);

// The set whose epoch is nearest `t` (ties: the later epoch). Throws InputError if `sets` is empty.
const Tle& nearest_tle(const std::vector<Tle>& sets, const UtcInstant& t);

}  // namespace magrec
