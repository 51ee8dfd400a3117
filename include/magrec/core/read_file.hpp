// Reading a whole input file into memory: the one way every reader opens its file, so that a
// missing or unreadable file is always "file: cannot open the <what>: <reason>" (exit 2).
#pragma once

#include <string>
#include <string_view>

namespace magrec {

// The bytes of `path`. `what` names the file in messages ("measurements file", "TLE file", ...).
// Throws InputError naming the path when it cannot be opened or read.
std::string read_file_text(const std::string& path, std::string_view what);

}  // namespace magrec
