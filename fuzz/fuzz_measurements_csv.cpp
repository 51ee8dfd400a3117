// libFuzzer harness: magrec::parse_measurements_csv (time,h1,h2,h3 CSV, nT).
// Accepts success or magrec::InputError; any other exception or crash is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "magrec/io/measurements_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return magrec::fuzz::run_parser(data, size, [](std::string_view text) { (void)magrec::parse_measurements_csv(text, "<fuzz>"); });
}
