// Test helper: runs a Python snippet with the system interpreter (/usr/bin/python3, which sees
// Debian's python3-* packages) and returns its standard output, so tests can compare against
// independent implementations (python3-sgp4, python3-skyfield, numpy).
#pragma once

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

namespace magrec::test {

inline std::string run_python(const std::string& script) {
  char path[] = "/tmp/magrec_test_XXXXXX.py";
  const int fd = mkstemps(path, 3);
  if (fd < 0) throw std::runtime_error("cannot create a temporary file for the Python script");
  close(fd);
  {
    std::ofstream out(path);
    out << script;
  }
  const std::string command = std::string("/usr/bin/python3 ") + path + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("cannot run /usr/bin/python3");
  std::string output;
  std::array<char, 4096> buffer{};
  while (fgets(buffer.data(), static_cast<int>(buffer.size()), pipe) != nullptr) output += buffer.data();
  const int status = pclose(pipe);
  std::remove(path);
  if (status != 0) throw std::runtime_error("python failed:\n" + output);
  return output;
}

// Whitespace-separated numbers of a text.
inline std::vector<double> parse_numbers(const std::string& text) {
  std::istringstream in(text);
  std::vector<double> values;
  double v = 0;
  while (in >> v) values.push_back(v);
  return values;
}

}  // namespace magrec::test
