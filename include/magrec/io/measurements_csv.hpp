// Reading and writing the magnetometer measurements CSV of docs/design.md §4.1.
//
// Format: a header line naming the columns, then one row per sample. Required columns
// `time,h1,h2,h3` in any order: `time` is ISO-8601 UTC (UtcInstant::parse), h1..h3 the field in
// nT in the device frame D. Extra columns are allowed and ignored (each one noted in `warnings`).
// Lines whose first non-blank character is '#' are comments; blank lines are skipped; CRLF line
// endings and a UTF-8 BOM are accepted; a field may be wrapped in double quotes (no embedded
// commas). Times must be strictly increasing. Every malformed input is an InputError
// `file:line: column: what is wrong` (InputLocation{file, line, field = column name}).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

struct MeasurementSeries {
  std::vector<UtcInstant> time;       // strictly increasing
  Eigen::Matrix3Xd h_device_nT;       // column k is the field at time[k], nT, device frame D
  std::vector<int> line;              // 1-based line of each row in `source` (empty when built in code)
  std::string source;                 // file name or label, for messages
  std::vector<std::string> warnings;  // e.g. ignored extra columns

  std::size_t size() const { return time.size(); }
};

// Parses the text of a measurements CSV; `source` names it in messages. Throws InputError.
MeasurementSeries parse_measurements_csv(std::string_view text, std::string_view source = "<string>");
// Reads and parses a file. Throws InputError (also when the file cannot be read).
MeasurementSeries read_measurements_csv(const std::string& path);

// The CSV text: header `time,h1,h2,h3`, times with 3 decimals of second (more, up to 9, when some
// time is not a whole millisecond, so that times round-trip exactly), h with `decimals` digits.
// Throws InputError when sizes disagree, times do not increase, or a value is not finite.
std::string format_measurements_csv(const MeasurementSeries& series, int decimals = 3);
// Writes format_measurements_csv() atomically: a temporary file in the same directory, then a
// rename over `path`. Throws InputError naming `path` when it cannot be written.
void write_measurements_csv(const std::string& path, const MeasurementSeries& series, int decimals = 3);

}  // namespace magrec
