// manifest.toml reader (toml++): the sessions of a batch with their files, windows and FIT.toml
// options ([defaults.*] under each [session.*]), every error naming the file, the line and the key.
// See batch_manifest.hpp. Times UTC.
#include "magrec/io/batch_manifest.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "fit_config_table.hpp"
#include "magrec/core/error.hpp"

namespace magrec {

namespace batch_manifest_internal {

const std::vector<std::string>& fit_tables() {
  static const std::vector<std::string> names = {"fit", "integrator", "environment"};
  return names;
}

class ManifestReader {
 public:
  ManifestReader(std::string source, std::string base_dir) : source_(std::move(source)), base_(std::move(base_dir)) {}

  [[noreturn]] void fail(const toml::node* node, const std::string& key, const std::string& what) const {
    throw InputError(InputLocation{source_, node != nullptr ? static_cast<int>(node->source().begin.line) : 0, key},
                     what);
  }

  std::string string(const toml::table& t, const std::string& name, const std::string& key, bool required) const {
    const toml::node* node = t.get(name);
    if (node == nullptr) {
      if (required) fail(&t, key, "missing (required)");
      return "";
    }
    const std::optional<std::string> v = node->value<std::string>();
    if (!v) fail(node, key, "must be a string");
    if (v->empty()) fail(node, key, "must not be empty");
    return *v;
  }

  std::string path(const toml::table& t, const std::string& name, const std::string& key, bool required) const {
    const std::string p = string(t, name, key, required);
    if (p.empty()) return p;
    const std::filesystem::path fp(p);
    return fp.is_absolute() ? p : (std::filesystem::path(base_) / fp).string();
  }

  std::optional<UtcInstant> instant(const toml::table& t, const std::string& name, const std::string& key) const {
    const std::string s = string(t, name, key, false);
    if (s.empty()) return std::nullopt;
    try {
      return UtcInstant::parse(s);
    } catch (const InputError& e) {
      fail(t.get(name), key, e.description());
    }
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_, base_;
};

// The FIT.toml tables of a session: the defaults' with the session's keys over them.
toml::table merged_fit_tables(const toml::table* defaults, const toml::table& session) {
  toml::table merged;
  for (const std::string& name : fit_tables()) {
    toml::table t;
    for (const toml::table* from : {defaults, &session}) {
      if (from == nullptr) continue;
      if (const toml::table* part = (*from)[name].as_table())
        for (const auto& [key, value] : *part) t.insert_or_assign(key, value);
    }
    if (!t.empty()) merged.insert_or_assign(name, std::move(t));
  }
  return merged;
}

}  // namespace batch_manifest_internal

BatchManifest parse_batch_manifest(const std::string& toml_text, const std::string& source,
                                   const std::string& base_dir) {
  using namespace batch_manifest_internal;
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(InputLocation{source, static_cast<int>(e.source().begin.line), ""}, std::string(e.description()));
  }
  const ManifestReader r(source, base_dir);
  BatchManifest m;
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k != "manifest_version" && k != "mission" && k != "defaults" && k != "session")
      r.fail(&node, k, "unknown key (manifest_version, [mission], [defaults], [[session]])");
  }
  if (const toml::node* v = root.get("manifest_version")) {
    const std::optional<long long> version = v->value_exact<long long>();
    if (!version || *version != 1) r.fail(v, "manifest_version", "must be 1 (the only version this magrec reads)");
  }
  if (const toml::node* node = root.get("mission")) {
    const toml::table* mission = node->as_table();
    if (mission == nullptr) r.fail(node, "mission", "must be a table");
    for (const auto& [key, value] : *mission) {
      const std::string k(key.str());
      if (k == "name") {
        m.name = r.string(*mission, "name", "mission.name", false);
      } else if (k == "simulated") {
        const std::optional<bool> b = value.value_exact<bool>();
        if (!b) r.fail(&value, "mission.simulated", "must be true or false");
        m.simulated = *b;
      } else if (k != "truth") {
        r.fail(&value, "mission." + k, "unknown key (name, simulated, [mission.truth])");
      }
    }
  }
  const toml::table* defaults = nullptr;
  if (const toml::node* node = root.get("defaults")) {
    defaults = node->as_table();
    if (defaults == nullptr) r.fail(node, "defaults", "must be a table");
    for (const auto& [key, value] : *defaults) {
      const std::string k(key.str());
      if (std::find(fit_tables().begin(), fit_tables().end(), k) == fit_tables().end())
        r.fail(&value, "defaults." + k, "unknown table (fit, integrator, environment: FIT.toml's)");
    }
  }
  const toml::node* sessions_node = root.get("session");
  if (sessions_node == nullptr) r.fail(nullptr, "session", "no [[session]] in the manifest");
  const toml::array* sessions = sessions_node->as_array();
  if (sessions == nullptr || sessions->empty()) r.fail(sessions_node, "session", "must be one or more [[session]] tables");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < sessions->size(); ++i) {
    const toml::table* t = (*sessions)[i].as_table();
    const std::string where = fmt::format("session[{}]", i + 1);
    if (t == nullptr) r.fail(&(*sessions)[i], where, "must be a table");
    BatchManifestSession s;
    for (const auto& [key, value] : *t) {
      const std::string k(key.str());
      static const std::vector<std::string> kKeys = {"id", "measurements", "tle", "from", "to", "truth"};
      if (std::find(kKeys.begin(), kKeys.end(), k) == kKeys.end() &&
          std::find(fit_tables().begin(), fit_tables().end(), k) == fit_tables().end())
        r.fail(&value, where + "." + k, "unknown key (id, measurements, tle, from, to, truth, [session.fit], ...)");
    }
    s.id = r.string(*t, "id", where + ".id", true);
    s.line = static_cast<int>(t->get("id")->source().begin.line);
    const bool plain = std::all_of(s.id.begin(), s.id.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
             c == '.';
    });
    if (!plain || s.id == "." || s.id == "..")
      r.fail(t->get("id"), where + ".id", "must be letters, digits, '_', '-' or '.' (it names the output folder)");
    if (!ids.insert(s.id).second) r.fail(t->get("id"), where + ".id", fmt::format("duplicate id '{}'", s.id));
    s.measurements = r.path(*t, "measurements", where + ".measurements", true);
    s.tle = r.path(*t, "tle", where + ".tle", true);
    s.truth = r.path(*t, "truth", where + ".truth", false);
    s.from = r.instant(*t, "from", where + ".from");
    s.to = r.instant(*t, "to", where + ".to");
    if (s.from && s.to && !(*s.from < *s.to)) r.fail(t->get("to"), where + ".to", "must be after 'from'");
    s.config = detail::fit_config_from_table(merged_fit_tables(defaults, *t), source);
    if (s.from) s.config.from = s.from;
    if (s.to) s.config.to = s.to;
    m.sessions.push_back(std::move(s));
  }
  return m;
}

BatchManifest read_batch_manifest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(InputLocation{path, 0, ""}, "cannot read the manifest");
  std::ostringstream s;
  s << in.rdbuf();
  const std::filesystem::path p(path);
  return parse_batch_manifest(s.str(), path, p.has_parent_path() ? p.parent_path().string() : ".");
}

}  // namespace magrec
