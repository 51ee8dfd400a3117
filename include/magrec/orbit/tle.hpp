// Two-line element sets: the data type, the parser, and selection of the set nearest a time.
//
// Units are those of the TLE format itself (degrees, revolutions per day, Earth radii⁻¹ for
// B*); SGP4 converts them. Every malformed input is an InputError naming file, line and the
// column field (`sats.tle:12: column 69 (checksum): bad checksum: expected 2, found 7`; the
// InputLocation has file, line and field = "column 69 (checksum)"; columns are 1-based as in the
// published TLE layout).
//
// Accepted: 2-line sets and 3-line sets (title line, optional "0 " prefix), any number per text,
// blank lines and '#' comment lines between sets, CRLF line endings, a UTF-8 BOM. Element lines
// must have exactly 69 columns after trailing whitespace is removed, except that line 2 may carry
// the three numbers (start, stop, step in minutes) that Vallado's verification file SGP4-VER.TLE
// appends after column 69; those are returned in Tle::test_range.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

// The start/stop/step columns after column 69 of line 2 in Vallado's SGP4-VER.TLE [minutes since epoch].
struct TleTestRange {
  double start_min = 0.0;
  double stop_min = 0.0;
  double step_min = 0.0;
};

struct TleParseOptions {
  // When false a wrong checksum is not an error; Tle::checksums_ok then tells. (SGP4-VER.TLE
  // contains five made-up error-case sets whose checksums are wrong.)
  bool verify_checksums = true;
};

struct Tle {
  std::string name;            // from the optional title line ("0 " prefix removed), else empty
  std::string catalog_number;  // columns 3-7 as written (Alpha-5 allowed, e.g. "A0001")
  long satnum = 0;             // numeric catalogue number (Alpha-5 decoded: A0001 -> 100001)
  char classification = 'U';
  std::string international_designator;  // columns 10-17, trimmed
  int epoch_year = 0;                    // four-digit year (57-99 -> 19xx, 00-56 -> 20xx)
  double epoch_day = 0.0;                // day of year with fraction, as written (1.0 = 1 Jan 00:00)
  UtcInstant epoch;                      // the same epoch, exact to the nanosecond
  double ndot_rev_per_day2 = 0.0;        // first time derivative of mean motion / 2  [rev/day²]
  double nddot_rev_per_day3 = 0.0;       // second time derivative of mean motion / 6 [rev/day³]
  double bstar_per_earth_radius = 0.0;   // B* drag term [1/Earth radii]
  int ephemeris_type = 0;
  int element_set_number = 0;
  double inclination_deg = 0.0;
  double raan_deg = 0.0;  // right ascension of the ascending node
  double eccentricity = 0.0;
  double arg_perigee_deg = 0.0;
  double mean_anomaly_deg = 0.0;
  double mean_motion_rev_per_day = 0.0;
  long revolution_number = 0;
  std::string line1, line2;                // the two element lines as read (trailing whitespace removed;
                                           // line2 keeps any verification start/stop/step columns)
  std::optional<TleTestRange> test_range;  // present when line 2 carries SGP4-VER.TLE's extra columns
  bool checksums_ok = true;                // false only when parsed with verify_checksums = false
  std::string source;                      // file name or label, for messages
  int line_number = 0;                     // 1-based line of `line1` in `source`
};

// Parses one set from its two element lines. `first_line_number` is the line of `line1` in
// `source`. Throws InputError.
Tle parse_tle(std::string_view line1, std::string_view line2, std::string_view source = "<string>",
              int first_line_number = 1, std::string_view name = {}, const TleParseOptions& options = {});

// Parses every set in a text: 2-line and 3-line (title line) sets, blank lines and lines starting
// with '#' between sets allowed. An empty text or one with no set is an error.
std::vector<Tle> parse_tle_text(std::string_view text, std::string_view source = "<string>",
                                const TleParseOptions& options = {});
// Reads and parses a file (throws InputError if it cannot be read).
std::vector<Tle> read_tle_file(const std::string& path, const TleParseOptions& options = {});

// The checksum of an element line: sum of the digits in columns 1-68, '-' counting 1, modulo 10.
int tle_checksum(std::string_view line);

// Decodes a catalogue-number field (5 characters, leading blanks allowed; Alpha-5 first letter
// A-Z without I and O: A0001 -> 100001). Throws InputError (no location) when malformed.
long decode_catalog_number(std::string_view field);

// Which object of a multi-object TLE file to use: a catalogue number (`--norad`) and/or a name
// (`--name`, matched case-insensitively against the title line, whole or as a part).
struct TleSelector {
  std::optional<long> norad;
  std::string name;
};

// The sets of one object. With a selector, the sets it matches (InputError naming `source` when
// none, or when a name matches several catalogue numbers); without, all sets when they share one
// catalogue number, else InputError listing the objects (number, name, count of sets).
std::vector<Tle> select_tle_object(const std::vector<Tle>& sets, const TleSelector& selector, std::string_view source);

// Refuses an element set whose epoch is more than `max_days` from `t` (SGP4 is not meaningful
// that far): InputError at the set's line, field "epoch", saying how many days.
void check_tle_epoch_near(const Tle& tle, const UtcInstant& t, double max_days = 30.0);

// The set whose epoch is nearest `t` (ties: the later epoch). Throws InputError if `sets` is empty.
const Tle& nearest_tle(const std::vector<Tle>& sets, const UtcInstant& t);

}  // namespace magrec
