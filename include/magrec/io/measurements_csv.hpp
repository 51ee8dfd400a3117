// Reading and writing the magnetometer measurements CSV of docs/design.md §4.1, and the telemetry
// dialects ground stations deliver.
//
// Format: a header line naming the columns, then one row per sample. The four roles `time`, `h1`,
// `h2`, `h3` are found by name, case-insensitively, among the aliases below, or by an explicit
// column map (`--columns time=utc,h1=mag_x,...`). A header name may carry a unit suffix in
// brackets or parentheses (`h1 [nT]`, `Bx (uT)`), which the stored values are converted from; the
// result is always nT in the device frame D. The separator is detected from the header line: `,`
// `;` or tab (whichever occurs most), else runs of blanks. With `;` or tab a decimal comma (`1,5`)
// is read as a decimal point. Times are ISO-8601 UTC, extended (2013-05-16T20:25:29.5Z) or basic
// (20130516T202529.5Z), or year-day (2013-136T20:25:29Z), or Unix seconds (TimeFormat::kUnix).
// Lines whose first non-blank character is '#' are comments; blank lines are skipped; LF, CRLF and
// CR-only line ends and a UTF-8 BOM are accepted; a field may be wrapped in double quotes (no
// embedded separators). Times must be strictly increasing, except that a row identical to an
// earlier row of the same time (a downlink repeat) is dropped and counted. Other columns are
// ignored (one warning), or returned as numbers when asked for (`extra_columns`). Every malformed
// input is an InputError `file:line: column: what is wrong`; with `skip_bad_rows` unreadable rows
// are dropped instead, counted and their first line numbers kept.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

// How the time column is written. kIso: ISO-8601 extended or basic, or year-day (detected per
// value); kUnix: seconds since 1970-01-01T00:00:00Z (UTC, leap seconds not counted), decimals allowed.
enum class TimeFormat { kIso, kUnix };

// Every option of the measurements reader, shared by `fit` (command line and FIT.toml [input]).
struct MeasurementsReadOptions {
  // Role (time, h1, h2, h3) -> header name (matched case-insensitively, unit suffix ignored).
  // Roles not given are found among the aliases.
  std::map<std::string, std::string> columns;
  // The unit of h1..h3 in the file ("nT", "uT", "mG", "G", "T"); empty: a header suffix, or nT.
  std::string unit;
  TimeFormat time_format = TimeFormat::kIso;
  // Drop rows that cannot be read (wrong field count, bad number or time) instead of refusing
  // the file; the count and the first line numbers are reported in warnings.
  bool skip_bad_rows = false;
  // Other columns to return as numbers (header names, case-insensitive), e.g. sun-sensor currents.
  std::vector<std::string> extra_columns;
  // Where the options came from, for messages ("--columns", "FIT.toml [input]").
  std::string columns_source = "--columns", unit_source = "--units";
};

// Parses "time=utc,h1=mag_x,h2=mag_y,h3=mag_z": roles time, h1, h2, h3 only, each at most once,
// names non-empty. Throws InputError naming `source`.
std::map<std::string, std::string> parse_column_map(std::string_view text, std::string_view source = "--columns");
// nT per unit of a field unit name: nT 1, uT (µT) 1e3, mG 100, G 1e5, T 1e9 (case of the prefix
// matters: mG is not MG); nullopt for anything else.
std::optional<double> field_unit_to_nT(std::string_view unit);
// "iso" or "unix"; throws InputError naming `source`.
TimeFormat parse_time_format(std::string_view text, std::string_view source = "--time-format");
// One time value in `format` (see TimeFormat). Throws InputError (no location) with the reason.
UtcInstant parse_measurement_time(std::string_view text, TimeFormat format);

struct MeasurementSeries {
  std::vector<UtcInstant> time;       // strictly increasing
  Eigen::Matrix3Xd h_device_nT;       // column k is the field at time[k], nT, device frame D
  std::vector<int> line;              // 1-based line of each row in `source` (empty when built in code)
  std::string source;                 // file name or label, for messages
  std::vector<std::string> warnings;  // e.g. ignored extra columns, dropped rows
  // Requested extra columns (MeasurementsReadOptions::extra_columns), by the name asked for; one
  // value per kept row, in the file's own unit.
  std::map<std::string, std::vector<double>> extra;
  std::size_t duplicates_dropped = 0;  // rows identical to an earlier row of the same time
  std::size_t bad_rows_dropped = 0;    // unreadable rows dropped (skip_bad_rows)
  std::vector<int> bad_row_lines;      // the first (up to 10) of them

  std::size_t size() const { return time.size(); }
};

// Parses the text of a measurements CSV; `source` names it in messages. Throws InputError.
MeasurementSeries parse_measurements_csv(std::string_view text, std::string_view source = "<string>",
                                         const MeasurementsReadOptions& options = {});
// Reads and parses a file. Throws InputError (also when the file cannot be read).
MeasurementSeries read_measurements_csv(const std::string& path, const MeasurementsReadOptions& options = {});

// After selecting an interval of `all` (kept rows): throws InputError naming the file when fewer
// than 2 are left, or too few for `free_parameters` + 3 biases (3 kept <= free + 3), blaming
// --from/--to only when an interval was given and the file itself has enough rows.
void check_enough_measurements(const MeasurementSeries& all, std::size_t kept, bool interval_given,
                               int free_parameters = 0);

// The CSV text: header `time,h1,h2,h3`, times with 3 decimals of second (more, up to 9, when some
// time is not a whole millisecond, so that times round-trip exactly), h with `decimals` digits.
// Throws InputError when sizes disagree, times do not increase, or a value is not finite.
std::string format_measurements_csv(const MeasurementSeries& series, int decimals = 3);
// Writes format_measurements_csv() atomically: a temporary file in the same directory, then a
// rename over `path`. Throws InputError naming `path` when it cannot be written.
void write_measurements_csv(const std::string& path, const MeasurementSeries& series, int decimals = 3);

}  // namespace magrec
