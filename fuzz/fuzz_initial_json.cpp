// libFuzzer harness: magrec::parse_initial_json (the --initial report.json / truth.json reader).
// Accepts success or magrec::InputError; any other exception or crash is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "magrec/io/report_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return magrec::fuzz::run_parser(data, size,
                                  [](std::string_view text) { (void)magrec::parse_initial_json(text, "<fuzz>"); });
}
