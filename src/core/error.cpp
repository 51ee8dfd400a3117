// Formatting of InputError messages as `file:line: field: what`.
#include "magrec/core/error.hpp"

#include <fmt/format.h>

namespace magrec {
namespace {
std::string format_input_error(const InputLocation& where, const std::string& what) {
  std::string prefix;
  if (!where.file.empty())
    prefix = where.line > 0 ? fmt::format("{}:{}: ", where.file, where.line) : fmt::format("{}: ", where.file);
  else if (where.line > 0) prefix = fmt::format("line {}: ", where.line);
  if (!where.field.empty()) prefix = fmt::format("{}{}: ", prefix, where.field);
  return fmt::format("{}{}", prefix, what);
}
}  // namespace

InputError::InputError(InputLocation where, const std::string& what)
    : std::runtime_error(format_input_error(where, what)), where_(std::move(where)), description_(what) {}

}  // namespace magrec
