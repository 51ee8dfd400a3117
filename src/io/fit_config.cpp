// FIT.toml reader (toml++), every error naming file, line and key.
#include "magrec/io/fit_config.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/text.hpp"
#include "magrec/estimate/physical_units.hpp"
#include "magrec/time/toml_instant.hpp"

#include "toml_values.hpp"

namespace magrec {
namespace tv = toml_values;

RobustLoss parse_robust_loss(const std::string& name, const InputLocation& where) {
  if (name == "none") return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  throw InputError(where, fmt::format("unknown robust loss '{}' (none, huber, cauchy)", name));
}

std::optional<Calibration> parse_calibration_choice(const std::string& name, const InputLocation& where) {
  if (name == "auto") return std::nullopt;
  for (Calibration c : {Calibration::kNone, Calibration::kScale, Calibration::kSymmetric, Calibration::kFull})
    if (name == calibration_name(c)) return c;
  throw InputError(where, fmt::format("unknown calibration '{}' (auto, none, scale, symmetric, full)", name));
}

GravityModel parse_gravity_model(const std::string& name, const InputLocation& where) {
  if (name == "wgs72") return GravityModel::kWgs72;
  if (name == "wgs72old") return GravityModel::kWgs72Old;
  if (name == "wgs84") return GravityModel::kWgs84;
  throw InputError(where, fmt::format("unknown gravity model '{}' (wgs72, wgs72old, wgs84)", name));
}

OpsMode parse_opsmode(const std::string& name, const InputLocation& where) {
  if (name == "i") return OpsMode::kImproved;
  if (name == "a") return OpsMode::kAfspc;
  throw InputError(where, fmt::format("unknown SGP4 opsmode '{}' (i, a)", name));
}

std::vector<std::string> parse_bias_regressor_columns(std::string_view text, std::string_view source) {
  std::vector<std::string> names;
  if (trim(text) == "none") return names;  // clears a configuration file's list from the command line
  if (trim(text).empty())
    throw InputError(InputLocation{"", 0, std::string(source)}, "no column named (give 'none' for none)");
  for (const std::string& item : split_trimmed(text, ',')) {
    if (item.empty())
      throw InputError(InputLocation{"", 0, std::string(source)}, fmt::format("empty column name in '{}'", text));
    if (std::find(names.begin(), names.end(), item) != names.end())
      throw InputError(InputLocation{"", 0, std::string(source)}, fmt::format("column '{}' named twice", item));
    names.push_back(item);
  }
  return names;
}

std::vector<double> parse_relaxation_times(std::string_view text, std::string_view source) {
  std::vector<double> out;
  for (const std::string& item : split_trimmed(text, ',')) {
    const std::optional<double> parsed = parse_finite_double(item);
    if (!parsed)
      throw InputError(InputLocation{"", 0, std::string(source)}, fmt::format("'{}' is not a number of seconds", item));
    if (!(*parsed >= 1.0 && *parsed <= 1e7))
      throw InputError(InputLocation{"", 0, std::string(source)},
                       fmt::format("relaxation time {} s outside [1, 1e7] s", item));
    out.push_back(*parsed);
  }
  return out;
}

namespace {

// A TOML list of strings (or of numbers) or one such value, as the comma-separated text the
// command-line option takes.
std::string list_text(const std::string& source, const toml::node& node, const std::string& key, bool numbers) {
  const auto one = [&](const toml::node& item) {
    return numbers ? fmt::format("{}", tv::finite_number(source, item, key)) : tv::string(source, item, key);
  };
  const toml::array* list = node.as_array();
  if (list == nullptr) return one(node);
  std::string text;
  bool first = true;
  for (const toml::node& item : *list) {
    text += (first ? "" : ",") + one(item);
    first = false;
  }
  return text;
}

}  // namespace

FitConfig parse_fit_config(const std::string& toml_text, const std::string& source) {
  const toml::table root = tv::parse_document(toml_text, source);
  FitConfig c;
  for (const auto& [section_key, section_node] : root) {
    const std::string section(section_key.str());
    const toml::table* table = section_node.as_table();
    if (table == nullptr)
      tv::fail(source, section_node, section,
               "must be a table ([fit], [bias], [integrator], [environment], [input], [gyro], [orbit])");
    for (const auto& [k, node] : *table) {
      const std::string key = section + "." + std::string(k.str());
      const InputLocation where{source, tv::line_of(node), key};
      if (key == "fit.max_iterations") {
        c.options.max_iterations = static_cast<int>(tv::integer(source, node, key, 0, 100000));
      } else if (key == "fit.threads") {
        c.threads = static_cast<int>(tv::integer(source, node, key, 1, 256));
      } else if (key == "fit.seed") {
        c.seed = static_cast<std::uint64_t>(tv::integer(source, node, key, 0, std::numeric_limits<long long>::max()));
      } else if (key == "fit.fix") {
        if (const toml::table* fix = node.as_table()) {
          for (const auto& [name, value] : *fix) {
            const std::string n(name.str());
            if (value.is_boolean()) {
              if (value.value<bool>().value_or(false)) c.options.fixed.by_name[n] = std::nullopt;
            } else {
              c.options.fixed.by_name[n] = tv::finite_number(source, value, key + "." + n);
            }
          }
        } else {
          const FixedParameters parsed = FixedParameters::parse(tv::string(source, node, key), source + " [fit.fix]");
          for (const auto& [n, v] : parsed.by_name) c.options.fixed.by_name[n] = v;
        }
        c.options.fixed.mask();  // validates the names now, with this file in the message
        try {
          check_fixed_values(c.options.fixed, source + " [fit.fix]");
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "fit.estimate_time_offset") {
        const std::optional<bool> v = node.value_exact<bool>();
        if (!v) tv::fail(source, node, key, "must be true or false");
        c.estimate_time_offset = *v;
      } else if (key == "fit.prior") {
        // "lambda=5.6:0.3" or a list of such strings (one prior each).
        const toml::array* list = node.as_array();
        std::vector<std::string> texts;
        if (list == nullptr) texts.push_back(tv::string(source, node, key));
        if (list != nullptr)
          for (const toml::node& item : *list) texts.push_back(tv::string(source, item, key));
        try {
          for (const std::string& text : texts) {
            std::vector<ParameterPrior> more = parse_priors(text, source + " [fit.prior]", c.options.priors);
            c.options.priors.insert(c.options.priors.end(), more.begin(), more.end());
          }
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "input.columns") {
        c.input.columns_source = source + " [input.columns]";
        if (const toml::table* map = node.as_table()) {
          std::string text;
          for (const auto& [role, name] : *map)
            text += std::string(role.str()) + "=" + tv::string(source, name, key + "." + std::string(role.str())) + ",";
          c.input.columns = parse_column_map(text, c.input.columns_source);
        } else {
          try {
            c.input.columns = parse_column_map(tv::string(source, node, key), c.input.columns_source);
          } catch (const InputError& e) {
            tv::fail(source, node, key, e.description());
          }
        }
      } else if (key == "input.units") {
        c.input.unit = tv::string(source, node, key);
        c.input.unit_source = source + " [input.units]";
        if (!field_unit_to_nT(c.input.unit)) tv::fail(source, node, key, "must be one of nT, uT, mG, G, T");
      } else if (key == "input.time_format") {
        try {
          c.input.time_format = parse_time_format(tv::string(source, node, key), source);
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "input.skip_bad_rows") {
        const std::optional<bool> v = node.value_exact<bool>();
        if (!v) tv::fail(source, node, key, "must be true or false");
        c.input.skip_bad_rows = *v;
      } else if (key == "gyro.file") {
        const std::string file = tv::string(source, node, key);
        if (file.empty()) tv::fail(source, node, key, "must not be empty");
        const std::filesystem::path path(file);
        c.gyro_file = path.is_absolute()
                          ? file
                          : (std::filesystem::path(source).parent_path() / path).lexically_normal().string();
      } else if (key == "gyro.columns") {
        c.gyro.columns_source = source + " [gyro.columns]";
        std::string text;
        if (const toml::table* map = node.as_table()) {
          for (const auto& [role, name] : *map)
            text += std::string(role.str()) + "=" + tv::string(source, name, key + "." + std::string(role.str())) + ",";
        } else {
          text = tv::string(source, node, key);
        }
        try {
          c.gyro.columns = parse_gyro_column_map(text, c.gyro.columns_source);
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "gyro.units") {
        c.gyro.unit = tv::string(source, node, key);
        c.gyro.unit_source = source + " [gyro.units]";
        if (!rate_unit_to_rad_s(c.gyro.unit)) tv::fail(source, node, key, "must be deg/s or rad/s");
      } else if (key == "gyro.time_format") {
        try {
          c.gyro.time_format = parse_time_format(tv::string(source, node, key), source);
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "gyro.use") {
        const std::optional<bool> v = node.value_exact<bool>();
        if (!v) tv::fail(source, node, key, "must be true or false");
        c.use_gyro = *v;
      } else if (key == "gyro.sigma_deg_s") {
        const double sigma_deg_s = tv::finite_number(source, node, key);
        if (!(sigma_deg_s > 0.0)) tv::fail(source, node, key, "must be > 0 deg/s (omit it to estimate the noise)");
        c.gyro_sigma_rad_s = sigma_deg_s * kRadPerDeg;
      } else if (key == "gyro.skip_bad_rows") {
        const std::optional<bool> v = node.value_exact<bool>();
        if (!v) tv::fail(source, node, key, "must be true or false");
        c.gyro.skip_bad_rows = *v;
      } else if (key == "orbit.norad") {
        c.orbit.norad = static_cast<long>(tv::integer(source, node, key, 1, 999999999));
      } else if (key == "orbit.name") {
        c.orbit.name = tv::string(source, node, key);
        if (c.orbit.name.empty()) tv::fail(source, node, key, "must not be empty");
      } else if (key == "fit.from") {
        c.from = tv::instant(source, node, key);
      } else if (key == "fit.to") {
        c.to = tv::instant(source, node, key);
      } else if (key == "fit.robust_loss") {
        c.options.robust_loss = parse_robust_loss(tv::string(source, node, key), where);
      } else if (key == "fit.robust_scale_nT") {
        c.options.robust_scale_nT = tv::finite_number(source, node, key);
        if (c.options.robust_scale_nT <= 0) tv::fail(source, node, key, "must be > 0");
      } else if (key == "fit.calibration") {
        c.calibration = parse_calibration_choice(tv::string(source, node, key), where);
      } else if (key == "fit.bias_drift") {
        const std::optional<bool> v = node.value_exact<bool>();
        if (!v) tv::fail(source, node, key, "must be true or false");
        c.options.bias_drift = *v;
      } else if (key == "bias.regressors") {
        if (const toml::array* list = node.as_array(); list != nullptr && list->empty()) {
          c.bias.columns.clear();
          continue;
        }
        try {
          c.bias.columns =
              parse_bias_regressor_columns(list_text(source, node, key, false), source + " [bias.regressors]");
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "bias.eclipse") {
        const std::optional<bool> v = node.value_exact<bool>();
        if (!v) tv::fail(source, node, key, "must be true or false");
        c.bias.eclipse = *v;
      } else if (key == "bias.eclipse_relax_s") {
        try {
          c.bias.eclipse_relax_s =
              parse_relaxation_times(list_text(source, node, key, true), source + " [bias.eclipse_relax_s]");
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "fit.torque_axis") {
        c.options.torque_axis = static_cast<int>(tv::integer(source, node, key, 1, 3));
      } else if (key == "fit.torque_rate") {
        const std::optional<bool> v = node.value_exact<bool>();
        if (!v) tv::fail(source, node, key, "must be true or false");
        c.options.torque_rate = *v;
      } else if (key == "fit.inertia_kg_m2") {
        std::vector<double> values;
        if (const toml::array* array = node.as_array()) {
          for (const toml::node& v : *array) values.push_back(tv::finite_number(source, v, key));
        } else {
          values.push_back(tv::finite_number(source, node, key));
        }
        try {
          c.inertia = inertia_from_values(values, source + " [fit.inertia_kg_m2]");
        } catch (const InputError& e) {
          tv::fail(source, node, key, e.description());
        }
      } else if (key == "integrator.relative_tolerance" || key == "integrator.absolute_tolerance") {
        const double v = tv::finite_number(source, node, key);
        if (!(v > 0 && v < 1e-3)) tv::fail(source, node, key, "must be in (0, 1e-3)");
        (key == "integrator.relative_tolerance" ? c.integrator.relative_tolerance : c.integrator.absolute_tolerance) =
            v;
      } else if (key == "environment.dut1_s") {
        c.dut1_s = tv::finite_number(source, node, key);
        if (std::abs(c.dut1_s) > 1.0) tv::fail(source, node, key, "|UT1 - UTC| is below 0.9 s by definition");
      } else if (key == "environment.gravity") {
        c.gravity = parse_gravity_model(tv::string(source, node, key), where);
      } else if (key == "environment.opsmode") {
        c.opsmode = parse_opsmode(tv::string(source, node, key), where);
      } else if (key == "environment.igrf_coefficients") {
        c.igrf_coefficients = tv::string(source, node, key);
      } else {
        tv::fail(source, node, key, "unknown key");
      }
    }
  }
  if (c.options.robust_loss != RobustLoss::kNone && c.options.robust_scale_nT <= 0)
    throw InputError(InputLocation{source, 0, "fit.robust_scale_nT"}, "a robust loss needs robust_scale_nT > 0");
  return c;
}

FitConfig read_fit_config(const std::string& path) {
  return parse_fit_config(read_file_text(path, "fit configuration"), path);
}

}  // namespace magrec
