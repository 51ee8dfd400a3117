// Checking output paths before any work (so that an unwritable --out or --aem is a bad-input
// error naming the path, not a filesystem failure after a long fit), and removing the figures of
// an earlier run that a --no-plot run would otherwise leave beside its new report.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace magrec {

// Creates `dir` if missing and proves it writable by creating and removing a probe file. Throws
// InputError (field `option`, e.g. "--out") naming the path when it is a file, cannot be created
// or cannot be written.
void prepare_output_directory(const std::string& dir, std::string_view option);
// Checks that `path` can be written as a file: not a directory, its directory exists (created if
// missing) and is writable. Throws InputError (field `option`) naming the path.
void check_output_file(const std::string& path, std::string_view option);
// The figure files a fit writes into its output directory.
const std::vector<std::string>& fit_figure_names();
// Removes fit_figure_names() from `dir` where present; returns the names removed.
std::vector<std::string> remove_stale_figures(const std::string& dir);

}  // namespace magrec
