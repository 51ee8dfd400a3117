// The `magrec batch` manifest reader, TOML and CSV (io/batch_manifest.hpp).
#include "magrec/io/batch_manifest.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <limits>
#include <set>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/text.hpp"

#include "toml_values.hpp"

namespace magrec {
namespace {

std::string resolve_manifest_path(const std::string& manifest, const std::string& path) {
  if (path.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(manifest).parent_path() / path).lexically_normal().string();
}

void check_manifest_entry(const BatchManifestEntry& e, const std::string& source, std::set<std::string>& ids) {
  const auto bad = [&](const char* key, const std::string& what) {
    throw InputError(InputLocation{source, e.line, key}, what);
  };
  if (e.id.empty()) bad("id", "is required");
  if (e.id.front() == '.')
    bad("id", fmt::format("{} must not start with a dot (it names the session's directory)", quoted_text(e.id)));
  for (const char c : e.id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-'))
      bad("id", fmt::format("{} may hold only letters, digits, '.', '_' and '-' (it names the session's directory)",
                            quoted_text(e.id)));
  if (!ids.insert(e.id).second) bad("id", fmt::format("{} names two sessions", quoted_text(e.id)));
  if (e.measurements_path.empty()) bad("measurements", "is required");
  if (e.tle_path.empty()) bad("tle", "is required");
  if (e.from && e.to && !(e.to->seconds_since(*e.from) > 0)) bad("to", "must be after from");
}

}  // namespace

BatchManifest parse_batch_manifest_toml(const std::string& text, const std::string& source) {
  namespace tv = toml_values;
  const toml::table root = tv::parse_document(text, source);
  BatchManifest m;
  m.source = source;
  std::string default_config;
  for (const auto& [k, node] : root) {
    const std::string key(k.str());
    if (key == "config") {
      default_config = resolve_manifest_path(source, tv::string(source, node, key));
    } else if (key == "session") {
      const toml::array* sessions = node.as_array();
      if (sessions == nullptr) tv::fail(source, node, key, "must be an array of tables ([[session]])");
      for (const toml::node& s : *sessions) {
        const toml::table* t = s.as_table();
        if (t == nullptr) tv::fail(source, s, key, "must be an array of tables ([[session]])");
        BatchManifestEntry e;
        e.line = tv::line_of(s);
        for (const auto& [sk, v] : *t) {
          const std::string name(sk.str());
          const std::string full = "session." + name;
          if (name == "id") e.id = tv::string(source, v, full);
          else if (name == "measurements")
            e.measurements_path = resolve_manifest_path(source, tv::string(source, v, full));
          else if (name == "tle") e.tle_path = resolve_manifest_path(source, tv::string(source, v, full));
          else if (name == "from") e.from = tv::instant(source, v, full);
          else if (name == "to") e.to = tv::instant(source, v, full);
          else if (name == "config") e.config_path = resolve_manifest_path(source, tv::string(source, v, full));
          else if (name == "initial") e.initial_path = resolve_manifest_path(source, tv::string(source, v, full));
          else if (name == "fix") e.fix = tv::string(source, v, full);
          else if (name == "seed")
            e.seed = static_cast<std::uint64_t>(tv::integer(source, v, full, 0, std::numeric_limits<long long>::max()));
          else tv::fail(source, v, full, "unknown key (id, measurements, tle, from, to, config, initial, fix, seed)");
        }
        m.sessions.push_back(std::move(e));
      }
    } else {
      tv::fail(source, node, key, "unknown key (config, [[session]])");
    }
  }
  std::set<std::string> ids;
  for (BatchManifestEntry& e : m.sessions) {
    if (e.config_path.empty()) e.config_path = default_config;
    check_manifest_entry(e, source, ids);
  }
  if (m.sessions.empty())
    throw InputError(InputLocation{source, 0, "session"}, "the manifest lists no session ([[session]])");
  return m;
}

BatchManifest parse_batch_manifest_csv(const std::string& text, const std::string& source) {
  BatchManifest m;
  m.source = source;
  std::vector<std::string> columns;
  std::set<std::string> ids;
  int line_number = 0;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    const std::string line(trim(std::string_view(text).substr(begin, end - begin)));
    begin = end + 1;
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    std::vector<std::string> cells;
    std::size_t from = 0;
    while (true) {
      const std::size_t comma = line.find(',', from);
      cells.emplace_back(
          trim(std::string_view(line).substr(from, comma == std::string::npos ? std::string::npos : comma - from)));
      if (comma == std::string::npos) break;
      from = comma + 1;
    }
    if (columns.empty()) {
      columns = cells;
      for (const std::string& c : columns)
        if (c != "id" && c != "measurements" && c != "tle" && c != "from" && c != "to" && c != "config" &&
            c != "initial" && c != "fix" && c != "seed")
          throw InputError(InputLocation{source, line_number, c},
                           "unknown column (id, measurements, tle, from, to, config, initial, fix, seed)");
      continue;
    }
    if (cells.size() > columns.size())
      throw InputError(InputLocation{source, line_number, ""},
                       fmt::format("{} cells, but the header names {} columns (a --fix list with commas: use the TOML "
                                   "manifest)",
                                   cells.size(), columns.size()));
    BatchManifestEntry e;
    e.line = line_number;
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const std::string& v = cells[c];
      if (v.empty()) continue;
      const std::string& name = columns[c];
      const InputLocation where{source, line_number, name};
      if (name == "id") e.id = v;
      else if (name == "measurements") e.measurements_path = resolve_manifest_path(source, v);
      else if (name == "tle") e.tle_path = resolve_manifest_path(source, v);
      else if (name == "from" || name == "to") {
        try {
          (name == "from" ? e.from : e.to) = UtcInstant::parse(v);
        } catch (const InputError& err) {
          throw InputError(where, err.description());
        }
      } else if (name == "config") e.config_path = resolve_manifest_path(source, v);
      else if (name == "initial") e.initial_path = resolve_manifest_path(source, v);
      else if (name == "fix") e.fix = v;
      else if (name == "seed") {
        std::size_t used = 0;
        unsigned long long seed = 0;
        try {
          seed = std::stoull(v, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != v.size() || v.front() == '-')
          throw InputError(where, fmt::format("{} is not a non-negative integer", quoted_text(v)));
        e.seed = seed;
      }
    }
    check_manifest_entry(e, source, ids);
    m.sessions.push_back(std::move(e));
  }
  if (columns.empty())
    throw InputError(InputLocation{source, 0, ""},
                     "empty manifest: a header row (id,measurements,tle,...) and one row per session");
  for (const char* required : {"id", "measurements", "tle"})
    if (std::find(columns.begin(), columns.end(), required) == columns.end())
      throw InputError(InputLocation{source, 1, required},
                       "the header has no such column (id, measurements and tle are required)");
  if (m.sessions.empty()) throw InputError(InputLocation{source, 0, ""}, "the manifest lists no session");
  return m;
}

BatchManifest read_batch_manifest(const std::string& path) {
  const std::string text = read_file_text(path, "batch manifest");
  const bool toml_form = path.size() >= 5 && to_lower(path.substr(path.size() - 5)) == ".toml";
  return toml_form ? parse_batch_manifest_toml(text, path) : parse_batch_manifest_csv(text, path);
}

}  // namespace magrec
