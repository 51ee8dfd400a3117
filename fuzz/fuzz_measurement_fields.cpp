// libFuzzer harness: the small parsers of the measurements options and values —
// parse_measurement_time (ISO-8601 extended / basic / year-day, Unix seconds), parse_column_map
// (--columns), field_unit_to_nT (--units) and parse_time_format (--time-format). The first byte
// chooses the parser, the rest is its text. Accepts success or magrec::InputError; anything else
// is a finding. A time that parses must print and parse back to itself.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "magrec/io/measurements_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t choice = data[0] % 5;
  return magrec::fuzz::run_parser(data + 1, size - 1, [choice](std::string_view text) {
    switch (choice) {
      case 0:
      case 1: {
        const auto format = choice == 0 ? magrec::TimeFormat::kIso : magrec::TimeFormat::kUnix;
        const magrec::UtcInstant t = magrec::parse_measurement_time(text, format);
        if (magrec::UtcInstant::parse(t.iso8601(9)) != t) __builtin_trap();
        break;
      }
      case 2:
        (void)magrec::parse_column_map(text);
        break;
      case 3:
        (void)magrec::field_unit_to_nT(text);
        break;
      default:
        (void)magrec::parse_time_format(text);
        break;
    }
  });
}
