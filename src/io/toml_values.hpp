// Reading typed values out of a parsed TOML document (toml++) with errors that name the file, the
// line and the key: the shared helpers of the TOML readers (FIT.toml, the batch manifest).
// Private to src/io.
#pragma once

#include <cmath>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "magrec/core/error.hpp"
#include "magrec/time/toml_instant.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec::toml_values {

// The parsed document; a syntax error is an InputError naming the file and line.
inline toml::table parse_document(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(InputLocation{source, static_cast<int>(e.source().begin.line), ""}, std::string(e.description()));
  }
}

inline int line_of(const toml::node& node) { return static_cast<int>(node.source().begin.line); }

[[noreturn]] inline void fail(const std::string& source, const toml::node& node, const std::string& key,
                              const std::string& what) {
  throw InputError(InputLocation{source, line_of(node), key}, what);
}

inline double finite_number(const std::string& source, const toml::node& node, const std::string& key) {
  const std::optional<double> v = node.value<double>();
  if (!v || !std::isfinite(*v)) fail(source, node, key, "must be a finite number");
  return *v;
}

inline long long integer(const std::string& source, const toml::node& node, const std::string& key, long long lo,
                         long long hi) {
  const std::optional<long long> v = node.value_exact<long long>();
  if (!v) fail(source, node, key, "must be an integer");
  if (*v < lo || *v > hi) fail(source, node, key, fmt::format("must be in {} .. {}", lo, hi));
  return *v;
}

inline std::string string(const std::string& source, const toml::node& node, const std::string& key) {
  const std::optional<std::string> v = node.value<std::string>();
  if (!v) fail(source, node, key, "must be a string");
  return *v;
}

inline UtcInstant instant(const std::string& source, const toml::node& node, const std::string& key) {
  try {
    if (const std::optional<UtcInstant> native = instant_from_toml(node)) return *native;
    const std::optional<std::string> v = node.value<std::string>();
    if (!v) fail(source, node, key, "must be a date-time (2013-05-16T20:25:29Z, quoted or not)");
    return UtcInstant::parse(*v);
  } catch (const InputError& e) {
    fail(source, node, key, e.description());
  }
}

}  // namespace magrec::toml_values
