// Gyro CSV (io/gyro_csv.hpp): the measurements reader (vector_csv.hpp) with the roles time, w1..w3
// and the rate units deg/s and rad/s. Result in rad/s, device frame D.
#include "magrec/io/gyro_csv.hpp"

#include <array>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/text.hpp"

#include "vector_csv.hpp"

namespace magrec {
namespace {

const std::array<std::vector<std::string_view>, 4>& gyro_aliases() {
  static const std::array<std::vector<std::string_view>, 4> aliases = {
      std::vector<std::string_view>{"time", "utc", "time_utc", "utc_time", "datetime", "date_time"},
      std::vector<std::string_view>{"w1", "wx", "omega1", "omega_x", "gyro_x", "gyrox", "gx"},
      std::vector<std::string_view>{"w2", "wy", "omega2", "omega_y", "gyro_y", "gyroy", "gy"},
      std::vector<std::string_view>{"w3", "wz", "omega3", "omega_z", "gyro_z", "gyroz", "gz"}};
  return aliases;
}

const detail::VectorCsvKind& gyro_csv_kind() {
  static const detail::VectorCsvKind kind{{"time", "w1", "w2", "w3"},
                                          &gyro_aliases(),
                                          &rate_unit_to_rad_s,
                                          "deg/s, rad/s",
                                          "rate",
                                          "rad/s",
                                          "--gyro-columns",
                                          "--gyro-units",
                                          "time=utc,w1=gyro_x,w2=gyro_y,w3=gyro_z",
                                          true,
                                          false};
  return kind;
}

}  // namespace

std::map<std::string, std::string> parse_gyro_column_map(std::string_view text, std::string_view source) {
  return detail::parse_role_map(text, source, gyro_csv_kind());
}

std::optional<double> rate_unit_to_rad_s(std::string_view unit) {
  const std::string u = to_lower(trim(unit));
  if (u == "rad/s") return 1.0;
  if (u == "deg/s") return kRadPerDeg;
  return std::nullopt;
}

GyroSeries parse_gyro_csv(std::string_view text, std::string_view source, const GyroReadOptions& options,
                          TimeFormat measurements_time_format) {
  MeasurementsReadOptions read;
  read.columns = options.columns;
  read.unit = options.unit;
  read.time_format = options.time_format.value_or(measurements_time_format);
  read.skip_bad_rows = options.skip_bad_rows;
  read.columns_source = options.columns_source;
  read.unit_source = options.unit_source;
  MeasurementSeries s = detail::parse_vector_csv(text, source, read, gyro_csv_kind());
  GyroSeries out;
  out.time = std::move(s.time);
  out.omega_device_rad_s = std::move(s.h_device_nT);  // converted to rad/s by the kind's unit factor
  out.line = std::move(s.line);
  out.source = std::move(s.source);
  out.warnings = std::move(s.warnings);
  return out;
}

GyroSeries read_gyro_csv(const std::string& path, const GyroReadOptions& options, TimeFormat measurements_time_format) {
  return parse_gyro_csv(read_file_text(path, "gyro file"), path, options, measurements_time_format);
}

}  // namespace magrec
