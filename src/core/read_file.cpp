// read_file_text(): a whole file into a string (core/read_file.hpp).
#include "magrec/core/read_file.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "magrec/core/error.hpp"

namespace magrec {

std::string read_file_text(const std::string& path, std::string_view what) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InputError(InputLocation{path, 0, ""}, fmt::format("cannot open the {}: {}", what, std::strerror(errno)));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(InputLocation{path, 0, ""}, fmt::format("cannot read the {}", what));
  return buffer.str();
}

}  // namespace magrec
