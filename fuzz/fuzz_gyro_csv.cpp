// libFuzzer harness: the gyro file reader (magrec::parse_gyro_csv, `magrec fit --gyro`) and its
// option parsers (parse_gyro_column_map for --gyro-columns, rate_unit_to_rad_s for --gyro-units).
// The first byte chooses the parser and, for the file, the options (a time format, --skip-bad-rows,
// a unit, a column map into a magnetometer-style file); the rest is the text. Accepts success or
// magrec::InputError; any other exception or crash is a finding, and so is a parsed series that
// breaks the reader's contract (strictly increasing times, one rate and one line per row, finite
// rates).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "magrec/io/gyro_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::uint8_t choice = size > 0 ? data[0] : 0;
  const std::uint8_t* text = size > 0 ? data + 1 : data;
  const std::size_t text_size = size > 0 ? size - 1 : 0;
  if ((choice & 0xC0) == 0x40)
    return magrec::fuzz::run_parser(text, text_size,
                                    [](std::string_view t) { (void)magrec::parse_gyro_column_map(t); });
  if ((choice & 0xC0) == 0x80)
    return magrec::fuzz::run_parser(text, text_size, [](std::string_view t) {
      const auto factor = magrec::rate_unit_to_rad_s(t);
      if (factor && !(*factor > 0.0)) __builtin_trap();
    });
  magrec::GyroReadOptions options;
  if (choice & 1) options.time_format = magrec::TimeFormat::kUnix;
  if (choice & 2) options.skip_bad_rows = true;
  if (choice & 4) options.unit = (choice & 8) ? "deg/s" : "rad/s";
  if (choice & 16) options.columns = {{"time", "utc"}, {"w1", "acc_x"}, {"w2", "acc_y"}, {"w3", "acc_z"}};
  const auto measurements_format = (choice & 32) ? magrec::TimeFormat::kUnix : magrec::TimeFormat::kIso;
  return magrec::fuzz::run_parser(text, text_size, [&](std::string_view t) {
    const magrec::GyroSeries s = magrec::parse_gyro_csv(t, "<fuzz>", options, measurements_format);
    for (std::size_t k = 1; k < s.size(); ++k)
      if (!(s.time[k - 1] < s.time[k])) __builtin_trap();
    if (static_cast<std::size_t>(s.omega_device_rad_s.cols()) != s.size() || s.line.size() != s.size())
      __builtin_trap();
    if (!s.omega_device_rad_s.allFinite()) __builtin_trap();
  });
}
