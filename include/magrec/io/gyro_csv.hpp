// Reading an onboard gyro's angular velocity from a CSV (`magrec fit --gyro FILE`), for the check
// of a reconstruction against it (estimate/gyro_check.hpp).
//
// The file is read by the measurements reader's machinery (io/measurements_csv.hpp), with the same
// dialects: separator detection, quoted fields, comments, decimal commas, ISO-8601 / year-day /
// Unix times, dropped downlink repeats, --skip-bad-rows, file:line:column errors. The roles are
// `time`, `w1`, `w2`, `w3` (ω about the device axes 1..3), found by name among the aliases below or
// by a column map (`--gyro-columns time=utc,w1=acc_x,w2=acc_y,w3=acc_z`), so that the gyro may
// live in the magnetometer's own file. The unit is deg/s or rad/s, from a header suffix
// (`w1 [deg/s]`) or from `--gyro-units`; with neither the file is refused: a rate read in the wrong
// unit differs by a factor 57, and a guess would pass unnoticed into the check. The result is
// rad/s in the device frame D (the gyro is taken to be aligned with the magnetometer).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "magrec/io/measurements_csv.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

struct GyroReadOptions {
  // Role (time, w1, w2, w3) -> header name; roles not given are found among the aliases.
  std::map<std::string, std::string> columns;
  std::string unit;                       // "deg/s" or "rad/s"; empty: the header's suffix (required then)
  std::optional<TimeFormat> time_format;  // nullopt: as the measurements file's (FitConfig::input)
  bool skip_bad_rows = false;
  // Where the options came from, for messages ("--gyro-columns", "FIT.toml [gyro.columns]").
  std::string columns_source = "--gyro-columns", unit_source = "--gyro-units";
};

struct GyroSeries {
  std::vector<UtcInstant> time;         // strictly increasing
  Eigen::Matrix3Xd omega_device_rad_s;  // column k: ω at time[k], rad/s, device frame D
  std::vector<int> line;                // 1-based line of each row
  std::string source;                   // file name, for messages
  std::vector<std::string> warnings;    // dropped repeats and rows
  std::size_t size() const { return time.size(); }
};

// "time=utc,w1=acc_x,w2=acc_y,w3=acc_z": roles time, w1, w2, w3 only. Throws InputError naming `source`.
std::map<std::string, std::string> parse_gyro_column_map(std::string_view text,
                                                         std::string_view source = "--gyro-columns");
// rad/s per unit of a rate unit name: "rad/s" 1, "deg/s" π/180; nullopt for anything else.
std::optional<double> rate_unit_to_rad_s(std::string_view unit);

// Parses the text of a gyro CSV; `measurements_time_format` is used when options.time_format is
// not given. Throws InputError `file:line: column: what is wrong`.
GyroSeries parse_gyro_csv(std::string_view text, std::string_view source, const GyroReadOptions& options,
                          TimeFormat measurements_time_format = TimeFormat::kIso);
GyroSeries read_gyro_csv(const std::string& path, const GyroReadOptions& options,
                         TimeFormat measurements_time_format = TimeFormat::kIso);

}  // namespace magrec
