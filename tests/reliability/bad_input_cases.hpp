// Reads the manifests of tests/data/bad/ (cases.tsv, known-issues.tsv): one malformed input per
// row, the magrec command line to run it through, the expected exit code and expected words of
// the error message. Text only; no frames or units.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace magrec::test {

struct BadInputCase {
  std::string file;     // under tests/data/bad/
  std::string command;  // with placeholders {file}, {good_tle}, {good_csv}, {truth}, {good_case}, {out}
  int expected_exit = 0;
  std::vector<std::string> words;  // each must appear in stderr (case-insensitive); ';'-separated in the file
  int line = 0;                    // in the manifest
};

inline std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!text.empty() && text.back() == sep) parts.emplace_back();
  return parts;
}

// Rows of a tab-separated manifest `file<TAB>command<TAB>expected_exit<TAB>expected_words`; '#'
// lines and blank lines are skipped, the first non-comment row is the header.
inline std::vector<BadInputCase> read_bad_input_manifest(const std::string& path) {
  std::vector<BadInputCase> cases;
  std::ifstream in(path);
  std::string text;
  bool header_seen = false;
  for (int number = 1; std::getline(in, text); ++number) {
    if (text.empty() || text[0] == '#') continue;
    if (!header_seen) {
      header_seen = true;
      continue;
    }
    const std::vector<std::string> cols = split(text, '\t');
    BadInputCase c;
    c.line = number;
    if (cols.size() >= 1) c.file = cols[0];
    if (cols.size() >= 2) c.command = cols[1];
    if (cols.size() >= 3) c.expected_exit = std::stoi(cols[2]);
    if (cols.size() >= 4)
      for (const std::string& w : split(cols[3], ';'))
        if (!w.empty()) c.words.push_back(w);
    cases.push_back(c);
  }
  return cases;
}

}  // namespace magrec::test
