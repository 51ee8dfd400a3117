// libFuzzer harness: magrec::parse_measurements_csv with its dialect options. The first byte of
// the input chooses the options (time format, --skip-bad-rows, a unit, a column map, extra
// columns), the rest is the file text: every separator, alias, unit suffix, time format and the
// duplicate / bad-row paths are reached. Accepts success or magrec::InputError; any other
// exception or crash is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "magrec/io/measurements_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::uint8_t choice = size > 0 ? data[0] : 0;
  magrec::MeasurementsReadOptions options;
  if (choice & 1) options.time_format = magrec::TimeFormat::kUnix;
  if (choice & 2) options.skip_bad_rows = true;
  if (choice & 4) options.unit = (choice & 8) ? "mG" : "uT";
  if (choice & 16) options.columns = {{"time", "utc"}, {"h1", "mag_x"}, {"h2", "mag_y"}, {"h3", "mag_z"}};
  if (choice & 32) options.extra_columns = {"sun2"};
  const std::uint8_t* text = size > 0 ? data + 1 : data;
  const std::size_t text_size = size > 0 ? size - 1 : 0;
  return magrec::fuzz::run_parser(text, text_size, [&](std::string_view t) {
    const magrec::MeasurementSeries s = magrec::parse_measurements_csv(t, "<fuzz>", options);
    // The reader's contract: strictly increasing times, one value per row in every column.
    for (std::size_t k = 1; k < s.size(); ++k)
      if (!(s.time[k - 1] < s.time[k])) __builtin_trap();
    if (static_cast<std::size_t>(s.h_device_nT.cols()) != s.size() || s.line.size() != s.size()) __builtin_trap();
    for (const auto& [name, values] : s.extra)
      if (values.size() != s.size()) __builtin_trap();
  });
}
