// The reader shared by the measurements CSV (h1..h3, a field) and the gyro CSV (w1..w3, an
// angular rate): one time column and three vector components found by role, with the dialects,
// units and error messages of io/measurements_csv.hpp. What differs between the two is described
// by a VectorCsvKind. Private to src/io.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "magrec/io/measurements_csv.hpp"

namespace magrec::detail {

struct VectorCsvKind {
  std::array<std::string_view, 4> roles;                        // "time" and the three components
  const std::array<std::vector<std::string_view>, 4>* aliases;  // header names of each role (lower case)
  std::optional<double> (*unit_factor)(std::string_view unit);  // to the stored unit; nullopt: unknown
  std::string_view unit_list;                                   // for messages: "nT, uT, mG, G, T"
  std::string_view quantity;                                    // "field", "rate"
  std::string_view stored_unit;                                 // "nT", "rad/s"
  std::string_view columns_option;                              // "--columns", "--gyro-columns"
  std::string_view units_option;                                // "--units", "--gyro-units"
  std::string_view map_example;     // a column map, for messages: "time=utc,h1=mag_x,h2=mag_y,h3=mag_z"
  bool unit_required = false;       // no header suffix and no option: refuse (true) or take factor 1 (false)
  bool warn_unused_columns = true;  // one warning naming the columns not read
};

const VectorCsvKind& magnetometer_csv_kind();

// The roles map of `text` ("time=utc,h1=mag_x,..."), roles of `kind` only. Throws InputError naming `source`.
std::map<std::string, std::string> parse_role_map(std::string_view text, std::string_view source,
                                                  const VectorCsvKind& kind);

// Parses the CSV text as parse_measurements_csv() does, for the roles and units of `kind`; the
// vectors, converted to kind.stored_unit, are returned in `h_device_nT`.
MeasurementSeries parse_vector_csv(std::string_view text, std::string_view source,
                                   const MeasurementsReadOptions& options, const VectorCsvKind& kind);

}  // namespace magrec::detail
