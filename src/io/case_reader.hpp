// The checked TOML reading of a CASE.toml, shared by session_case.cpp (the session) and mission.cpp
// (its [mission] table): every value checked, every error naming the file, the line and the key.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>
#include <Eigen/Core>

#include "magrec/core/error.hpp"
#include "magrec/simulate/session_case.hpp"

namespace magrec::detail {

class CaseReader {
 public:
  CaseReader(const toml::table& root, std::string source) : root_(root), source_(std::move(source)) {}

  [[noreturn]] void fail(const toml::node* node, const std::string& key, const std::string& what) const {
    const int line = node != nullptr ? static_cast<int>(node->source().begin.line) : 0;
    throw InputError(InputLocation{source_, line, key}, what);
  }

  const toml::node* find(const std::string& key) const { return root_.at_path(key).node(); }

  double number(const std::string& key, std::optional<double> fallback = std::nullopt) const {
    const toml::node* node = find(key);
    if (node == nullptr) {
      if (fallback) return *fallback;
      fail(nullptr, key, "missing (required)");
    }
    const std::optional<double> v = node->value<double>();
    if (!v) fail(node, key, "must be a number");
    if (!std::isfinite(*v)) fail(node, key, fmt::format("must be finite, got {}", *v));
    return *v;
  }

  std::vector<double> numbers(const std::string& key, std::optional<std::size_t> size, bool required) const {
    const toml::node* node = find(key);
    if (node == nullptr) {
      if (required) fail(nullptr, key, "missing (required)");
      return {};
    }
    const toml::array* array = node->as_array();
    if (array == nullptr) fail(node, key, "must be an array of numbers");
    std::vector<double> out;
    for (const toml::node& item : *array) {
      const std::optional<double> v = item.value<double>();
      if (!v || !std::isfinite(*v)) fail(&item, key, "every element must be a finite number");
      out.push_back(*v);
    }
    if (size && out.size() != *size) fail(node, key, fmt::format("must have {} elements, has {}", *size, out.size()));
    return out;
  }

  std::optional<std::string> string(const std::string& key) const {
    const toml::node* node = find(key);
    if (node == nullptr) return std::nullopt;
    const std::optional<std::string> v = node->value<std::string>();
    if (!v) fail(node, key, "must be a string");
    return v;
  }

  std::optional<long long> integer(const std::string& key) const {
    const toml::node* node = find(key);
    if (node == nullptr) return std::nullopt;
    const std::optional<long long> v = node->value_exact<long long>();
    if (!v) fail(node, key, "must be an integer");
    return v;
  }

  const toml::node* node(const std::string& key) const { return find(key); }

  // A 3x3 matrix as three rows of three numbers; nullopt when absent.
  std::optional<Eigen::Matrix3d> matrix3(const std::string& key) const {
    const toml::node* node = find(key);
    if (node == nullptr) return std::nullopt;
    const toml::array* rows = node->as_array();
    if (rows == nullptr || rows->size() != 3) fail(node, key, "must be 3 rows of 3 numbers: [[..], [..], [..]]");
    Eigen::Matrix3d m;
    for (std::size_t i = 0; i < 3; ++i) {
      const toml::array* row = (*rows)[i].as_array();
      if (row == nullptr || row->size() != 3) fail(&(*rows)[i], key, "must be 3 rows of 3 numbers: [[..], [..], [..]]");
      for (std::size_t j = 0; j < 3; ++j) {
        const std::optional<double> v = (*row)[j].value<double>();
        if (!v || !std::isfinite(*v)) fail(&(*row)[j], key, "every element must be a finite number");
        m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = *v;
      }
    }
    return m;
  }

 private:
  const toml::table& root_;
  std::string source_;
};

// Parses a CASE.toml's text into its table (InputError with the line for bad TOML).
toml::table parse_case_toml(const std::string& toml_text, const std::string& source);

// The session of a parsed CASE.toml; `extra_sections` are accepted besides the session's own
// (their keys are checked by their reader).
SessionCase session_case_from_table(const toml::table& root, const std::string& source, const std::string& base_dir,
                                    const std::vector<std::string>& extra_sections = {});

}  // namespace magrec::detail
