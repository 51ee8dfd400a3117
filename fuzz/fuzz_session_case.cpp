// libFuzzer harness: magrec::parse_session_case (CASE.toml of `magrec simulate`). tle_file paths resolve under a
// directory that does not exist, so the harness reads no files. Accepts success or magrec::InputError; any other
// exception or crash is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/simulate/session_case.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return magrec::fuzz::run_parser(data, size, [](std::string_view text) {
    (void)magrec::parse_session_case(std::string(text), "<fuzz>", "/nonexistent-magrec-fuzz");
  });
}
