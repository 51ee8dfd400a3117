// Shared body of the libFuzzer harnesses in fuzz/: feeds the fuzzer's bytes, as text, to one magrec
// parser. A parser may accept the input or reject it with magrec::InputError; anything else (another
// exception, a crash, a sanitizer report, a hang) is a finding. No frames or units: bytes only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "magrec/core/error.hpp"

namespace magrec::fuzz {

// The input as text (any bytes, including NUL, are kept).
inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Calls parse(text); swallows InputError only, so every other exception reaches libFuzzer, which
// reports it as a crash ("deadly signal" from std::terminate).
template <class Parse>
int run_parser(const std::uint8_t* data, std::size_t size, Parse&& parse) {
  try {
    parse(as_text(data, size));
  } catch (const magrec::InputError&) {
    // expected rejection of malformed input
  }
  return 0;
}

}  // namespace magrec::fuzz
