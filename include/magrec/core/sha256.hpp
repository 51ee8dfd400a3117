// SHA-256 (FIPS 180-4) of bytes, as lower-case hex: the fingerprint of every input file recorded
// in report.json, so that a result names exactly the data it came from. OpenSSL's libcrypto.
#pragma once

#include <string>
#include <string_view>

namespace magrec {

std::string sha256_hex(std::string_view bytes);

}  // namespace magrec
