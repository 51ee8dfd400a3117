// Replays every input under tests/data/fuzz-regressions/<harness>/ (crashes found by the fuzz/
// harnesses) through the same parser: each must be accepted or rejected with InputError; any other
// exception fails the test (a crash fails it too, and the sanitizer build names the fault). Inputs
// listed in tests/data/fuzz-regressions/OPEN (fix pending elsewhere) are skipped and printed.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <typeinfo>

#include <gtest/gtest.h>

#include "common/cli_runner.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/aem.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/io/report_json.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/session_case.hpp"

namespace magrec::test {
namespace {

const std::map<std::string, std::function<void(const std::string&)>>& parsers() {
  static const std::map<std::string, std::function<void(const std::string&)>> table = {
      {"tle", [](const std::string& t) { (void)parse_tle_text(t, "<regression>"); }},
      {"measurements_csv", [](const std::string& t) { (void)parse_measurements_csv(t, "<regression>"); }},
      {"session_case",
       [](const std::string& t) { (void)parse_session_case(t, "<regression>", "/nonexistent-magrec-fuzz"); }},
      {"fit_config", [](const std::string& t) { (void)parse_fit_config(t, "<regression>"); }},
      {"initial_json", [](const std::string& t) { (void)parse_initial_json(t, "<regression>"); }},
      {"aem", [](const std::string& t) { (void)parse_aem(t, "<regression>"); }},
  };
  return table;
}

// "<harness>/<file>" of the findings whose fix is still pending (tests/data/fuzz-regressions/OPEN).
std::set<std::string> open_findings(const std::filesystem::path& root) {
  std::set<std::string> names;
  std::ifstream in(root / "OPEN");
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') names.insert(line.substr(0, line.find('\t')));
  return names;
}

TEST(FuzzRegressions, EveryInputIsAcceptedOrInputError) {
  const std::filesystem::path root = std::filesystem::path(MAGREC_TEST_DATA_DIR) / "fuzz-regressions";
  const std::set<std::string> open = open_findings(root);
  int replayed = 0;
  for (const auto& [harness, parse] : parsers()) {
    const std::filesystem::path dir = root / harness;
    if (!std::filesystem::is_directory(dir)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (!entry.is_regular_file()) continue;
      if (open.count(harness + "/" + entry.path().filename().string())) {
        std::printf("open finding, not replayed: %s/%s\n", harness.c_str(), entry.path().filename().string().c_str());
        continue;
      }
      ++replayed;
      const std::string text = slurp(entry.path());
      try {
        parse(text);
      } catch (const InputError&) {
        // a clear rejection is what we want
      } catch (const std::exception& e) {
        ADD_FAILURE() << entry.path() << ": " << typeid(e).name() << ": " << e.what();
      }
    }
  }
  RecordProperty("replayed", replayed);
}

// The harness folders of tests/data/fuzz-regressions/ are exactly the parsers above.
TEST(FuzzRegressions, FoldersNameKnownHarnesses) {
  const std::filesystem::path root = std::filesystem::path(MAGREC_TEST_DATA_DIR) / "fuzz-regressions";
  if (!std::filesystem::is_directory(root)) GTEST_SKIP() << "no regressions yet";
  for (const auto& entry : std::filesystem::directory_iterator(root))
    if (entry.is_directory()) {
      EXPECT_TRUE(parsers().count(entry.path().filename().string())) << entry.path();
    }
}

}  // namespace
}  // namespace magrec::test
