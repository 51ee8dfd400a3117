// Error types shared by every layer of magrec.
//
// magrec never crashes or silently skips on bad input: a parser throws InputError carrying the
// place (file, line, column or field) and what is wrong; the command line turns it into
// `file:line: what is wrong` and exit code 2. NumericalError is for a computation that cannot
// proceed (e.g. SGP4 decay, a diverging integration); the caller decides whether that is fatal.
#pragma once

#include <stdexcept>
#include <string>

namespace magrec {

// Where in an input an error was found. Empty file / zero line / empty field mean "not applicable".
struct InputLocation {
  std::string file;   // path or a label such as "<string>"
  int line = 0;       // 1-based line number, 0 if unknown
  std::string field;  // e.g. "columns 19-32 (epoch)", or a CSV column / TOML key name
};

// Bad user input: a malformed file, an out-of-range value, an impossible option.
class InputError : public std::runtime_error {
 public:
  InputError(InputLocation where, const std::string& what);
  explicit InputError(const std::string& what) : InputError(InputLocation{}, what) {}
  const InputLocation& where() const noexcept { return where_; }
  // The bare description without the location prefix.
  const std::string& description() const noexcept { return description_; }

 private:
  InputLocation where_;
  std::string description_;
};

// A computation that could not be carried out (not the user's fault in the input's syntax).
class NumericalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace magrec
