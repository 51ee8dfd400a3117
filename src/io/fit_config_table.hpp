// FIT.toml's tables already parsed: the reader behind parse_fit_config(), for files that carry
// FIT.toml tables inside them (the batch manifest's [defaults.fit] and [session.fit]); errors keep
// the lines of the nodes in their own file.
#pragma once

#include <string>

#include <toml++/toml.h>

#include "magrec/io/fit_config.hpp"

namespace magrec::detail {

// `root` holds the tables [fit], [integrator], [environment]; unknown keys are errors.
FitConfig fit_config_from_table(const toml::table& root, const std::string& source);

}  // namespace magrec::detail
