// Writing an output file atomically: the content goes to a temporary file in the same directory,
// which is then renamed over the target, so an interrupted run never leaves a half-written file.
#pragma once

#include <string>
#include <string_view>

namespace magrec {

// Throws InputError naming `path` when the file cannot be written.
void write_file_atomically(const std::string& path, std::string_view content);

}  // namespace magrec
