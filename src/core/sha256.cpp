// sha256_hex() through OpenSSL's EVP interface (core/sha256.hpp).
#include "magrec/core/sha256.hpp"

#include <openssl/evp.h>

#include <array>

#include <fmt/format.h>

#include "magrec/core/error.hpp"

namespace magrec {

std::string sha256_hex(std::string_view bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr) != 1 || length != 32)
    throw NumericalError("SHA-256: OpenSSL's EVP_Digest failed");
  std::string hex;
  hex.reserve(64);
  for (unsigned int k = 0; k < length; ++k) hex += fmt::format("{:02x}", digest[k]);
  return hex;
}

}  // namespace magrec
