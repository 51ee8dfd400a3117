// A TOML native date or date-time (toml++) as a UtcInstant, so that configuration files may write
// `t1 = 2013-05-16T20:25:29Z` as well as the quoted string. Header-only; used by the FIT.toml and
// CASE.toml readers. A local date-time (no offset) is taken as UTC, as the ISO parser does; a
// non-zero offset is refused by UtcInstant::parse.
#pragma once

#include <cstdlib>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

// nullopt when `node` is neither a date nor a date-time; throws InputError (no location) when the
// value is not a valid UTC instant.
inline std::optional<UtcInstant> instant_from_toml(const toml::node& node) {
  std::string text;
  const auto date_text = [](const toml::date& d) {
    return fmt::format("{:04d}-{:02d}-{:02d}", static_cast<int>(d.year), static_cast<int>(d.month),
                       static_cast<int>(d.day));
  };
  const auto time_text = [](const toml::time& t) {
    return fmt::format("{:02d}:{:02d}:{:02d}.{:09d}", static_cast<int>(t.hour), static_cast<int>(t.minute),
                       static_cast<int>(t.second), static_cast<long>(t.nanosecond));
  };
  if (const auto* d = node.as_date()) {
    text = date_text(d->get());
  } else if (const auto* dt = node.as_date_time()) {
    const toml::date_time& v = dt->get();
    text = date_text(v.date) + "T" + time_text(v.time);
    if (v.offset) {
      const int minutes = v.offset->minutes;
      text += fmt::format("{}{:02d}:{:02d}", minutes < 0 ? '-' : '+', std::abs(minutes) / 60, std::abs(minutes) % 60);
    }
  } else {
    return std::nullopt;
  }
  return UtcInstant::parse(text);
}

}  // namespace magrec
