// docs/cli.md against the program's own --help texts: every option each command prints (name and
// description, joined over wrapped lines) must appear in docs/cli.md as "| `--name` | description |",
// so that the documentation and the program cannot drift apart.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "common/cli_runner.hpp"

namespace magrec::test {
namespace {

struct HelpOption {
  std::string name, description;
};

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(' ');
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(' ') - b + 1);
}

// The options of a CLI11 help text (the "Options:" block), --help itself left out.
std::vector<HelpOption> parse_help(const std::string& help) {
  std::vector<HelpOption> options;
  std::istringstream in(help);
  std::string line;
  bool in_options = false;
  while (std::getline(in, line)) {
    if (line.rfind("Options:", 0) == 0) {
      in_options = true;
      continue;
    }
    if (!in_options) continue;
    if (trimmed(line).empty()) break;
    if (line.rfind("  -", 0) == 0) {
      const std::size_t gap = line.find("  ", 2);
      const std::string left = line.substr(2, gap == std::string::npos ? std::string::npos : gap - 2);
      HelpOption o;
      const std::size_t dd = left.find("--");
      o.name = left.substr(dd, left.find_first_of(" ,", dd) - dd);
      if (gap != std::string::npos) o.description = trimmed(line.substr(gap));
      options.push_back(o);
    } else if (!options.empty()) {
      const std::string more = trimmed(line);
      options.back().description += (options.back().description.empty() ? "" : " ") + more;
    }
  }
  std::erase_if(options, [](const HelpOption& o) { return o.name == "--help"; });
  return options;
}

class DocsCli : public CliTest {};

TEST_F(DocsCli, EveryHelpOptionIsDocumentedWithTheSameText) {
  const std::string docs = slurp(std::string(MAGREC_TEST_DATA_DIR) + "/../../docs/cli.md");
  ASSERT_FALSE(docs.empty());
  std::size_t checked = 0;
  for (const std::string command : {"", "fit", "batch", "simulate", "propagate", "field", "plot"}) {
    const CliResult r = run(command + " --help");
    ASSERT_EQ(r.exit_code, 0) << command << "\n" << r.err;
    const std::vector<HelpOption> options = parse_help(r.out);
    EXPECT_FALSE(options.empty()) << "no options parsed from `magrec " << command << " --help`:\n" << r.out;
    for (const HelpOption& o : options) {
      const std::string row = "| `" + o.name + "` | " + o.description + " |";
      EXPECT_NE(docs.find(row), std::string::npos)
          << "docs/cli.md lacks the row of `magrec " << command << " --help`:\n"
          << row;
      ++checked;
    }
  }
  EXPECT_GE(checked, 25u);
}

}  // namespace
}  // namespace magrec::test
