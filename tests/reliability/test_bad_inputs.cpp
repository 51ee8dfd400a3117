// Runs every malformed input of tests/data/bad/cases.tsv through the built `magrec` program
// (MAGREC_CLI_PATH) and checks the exit code and the words of the error message on stderr.
// Rows whose command starts with '@' call a parser in process instead (for formats no command
// reads, e.g. AEM): exit 0 = accepted, 2 = InputError, 3 = any other exception.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bad_input_cases.hpp"
#include "common/cli_runner.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/aem.hpp"

namespace magrec::test {
namespace {

const std::string kBadDir = std::string(MAGREC_TEST_DATA_DIR) + "/bad";

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

std::vector<BadInputCase> manifest() { return read_bad_input_manifest(kBadDir + "/cases.tsv"); }

class BadInput : public CliTest, public ::testing::WithParamInterface<BadInputCase> {};

CliResult run_in_process(const std::string& parser, const std::string& path) {
  CliResult r;
  try {
    if (parser == "@parse_aem") {
      (void)parse_aem(slurp(path), path);
    } else {
      r.err = "unknown in-process parser " + parser;
      return r;
    }
    r.exit_code = 0;
  } catch (const InputError& e) {
    r.exit_code = 2;
    r.err = e.what();
  } catch (const std::exception& e) {
    r.exit_code = 3;
    r.err = e.what();
  }
  return r;
}

TEST_P(BadInput, ExitCodeAndMessage) {
  const BadInputCase& c = GetParam();
  const std::string file = kBadDir + "/" + c.file;
  ASSERT_TRUE(std::filesystem::exists(file)) << file;
  CliResult r;
  if (!c.command.empty() && c.command[0] == '@') {
    r = run_in_process(replace_all(c.command, " {file}", ""), file);
  } else {
    std::string command = c.command;
    command = replace_all(command, "{file}", "'" + file + "'");
    command = replace_all(command, "{good_tle}", "'" + kBadDir + "/good/satellite.tle'");
    command = replace_all(command, "{good_csv}", "'" + kBadDir + "/good/short.csv'");
    command = replace_all(command, "{truth}", "'" + kBadDir + "/good/truth.json'");
    command = replace_all(command, "{good_case}", "'" + kBadDir + "/good/case.toml'");
    command = replace_all(command, "{bad}", kBadDir);
    command = replace_all(command, "{out}", "'" + path("out").string() + "'");
    r = run(command);
  }
  EXPECT_EQ(r.exit_code, c.expected_exit) << "cases.tsv:" << c.line << " " << c.file << "\nstderr:\n" << r.err;
  for (const std::string& word : c.words)
    EXPECT_NE(lower(r.err).find(lower(word)), std::string::npos)
        << "cases.tsv:" << c.line << " " << c.file << ": '" << word << "' not in stderr:\n"
        << r.err;
  EXPECT_EQ(lower(r.err).find("internal error"), std::string::npos) << r.err;
}

std::string case_name(const ::testing::TestParamInfo<BadInputCase>& info) {
  std::string name = info.param.file;
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name + "_" + std::to_string(info.param.line);
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput, ::testing::ValuesIn(manifest()), case_name);

// The corpus is at least 30 inputs and every file of tests/data/bad/ is in one of the manifests.
TEST(BadInputCorpus, EveryFileIsListed) {
  std::set<std::string> listed;
  for (const auto& c : manifest()) listed.insert(c.file);
  const std::size_t n_cases = listed.size();
  for (const auto& c : read_bad_input_manifest(kBadDir + "/known-issues.tsv")) listed.insert(c.file);
  EXPECT_GE(n_cases, 30u);
  for (const auto& entry : std::filesystem::directory_iterator(kBadDir)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name == "cases.tsv" || name == "known-issues.tsv" || name == "make_bad.py" || name == "README.md") continue;
    EXPECT_TRUE(listed.count(name)) << name << " is in neither cases.tsv nor known-issues.tsv";
  }
}

}  // namespace
}  // namespace magrec::test
