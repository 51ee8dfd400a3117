// libFuzzer harness: magrec::parse_fit_config (FIT.toml of `magrec fit`).
// Accepts success or magrec::InputError; any other exception or crash is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "magrec/io/fit_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return magrec::fuzz::run_parser(
      data, size, [](std::string_view text) { (void)magrec::parse_fit_config(std::string(text), "<fuzz>"); });
}
