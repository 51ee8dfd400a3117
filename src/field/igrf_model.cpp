// Reading an IAGA-format IGRF coefficient table and interpolating it to a date (see igrf.hpp).
// Coefficients in nT (SV column in nT/year), dates in decimal years.
#include <algorithm>
#include <charconv>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "magrec/core/data_path.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/text.hpp"
#include "magrec/field/igrf.hpp"

namespace magrec {
namespace {

bool parse_double(std::string_view token, double& value) {
  const std::optional<double> v = parse_finite_double(token);
  if (v) value = *v;
  return v.has_value();
}

bool parse_int(std::string_view token, int& value) {
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && end == token.data() + token.size();
}

// "2025-30" -> (2025, 2030); "2020-25" -> (2020, 2025); "1995-2000" -> (1995, 2000).
bool parse_sv_span(std::string_view token, double& start, double& end) {
  const auto dash = token.find('-');
  if (dash == std::string_view::npos || dash == 0) return false;
  int first = 0, last = 0;
  if (!parse_int(token.substr(0, dash), first) || !parse_int(token.substr(dash + 1), last)) return false;
  const std::size_t last_digits = token.size() - dash - 1;
  if (last_digits == 2) {
    last += first / 100 * 100;
    if (last <= first) last += 100;
  } else if (last_digits != 4) {
    return false;
  }
  if (last <= first) return false;
  start = first;
  end = last;
  return true;
}

class TableParser {
 public:
  explicit TableParser(std::string label) : label_(std::move(label)) {}

  [[noreturn]] void fail(int line, const std::string& field, const std::string& what) const {
    throw InputError(InputLocation{label_, line, field}, what);
  }

  void header(std::string_view line, int line_number, std::vector<double>& epochs, double& valid_until) {
    const auto tokens = split_whitespace(line);
    if (tokens.size() < 5 || tokens[0] != "g/h" || tokens[1] != "n" || tokens[2] != "m")
      fail(line_number, "header",
           "expected the header row 'g/h n m <epoch> ... <epoch> <SV span>' (e.g. '... 2025.0 2025-30')");
    for (std::size_t i = 3; i + 1 < tokens.size(); ++i) {
      double epoch = 0.0;
      if (!parse_double(tokens[i], epoch))
        fail(line_number, fmt::format("header column {}", i + 1), fmt::format("'{}' is not an epoch year", tokens[i]));
      if (!epochs.empty() && epoch <= epochs.back())
        fail(line_number, fmt::format("header column {}", i + 1),
             fmt::format("epoch {} does not follow {} (epochs must increase)", tokens[i], epochs.back()));
      epochs.push_back(epoch);
    }
    double sv_start = 0.0;
    if (!parse_sv_span(tokens.back(), sv_start, valid_until))
      fail(line_number, fmt::format("header column {}", tokens.size()),
           fmt::format("'{}' is not a secular-variation span such as '2025-30'", tokens.back()));
    if (sv_start != epochs.back())
      fail(
          line_number, fmt::format("header column {}", tokens.size()),
          fmt::format("secular-variation span '{}' does not start at the last epoch {}", tokens.back(), epochs.back()));
  }

 private:
  std::string label_;
};

int highest_nonzero_degree(const std::array<double, IgrfSnapshot::kCoefficientCount>& g,
                           const std::array<double, IgrfSnapshot::kCoefficientCount>& h, int max_degree) {
  for (int n = max_degree; n >= 1; --n)
    for (int m = 0; m <= n; ++m)
      if (g[IgrfSnapshot::index(n, m)] != 0.0 || h[IgrfSnapshot::index(n, m)] != 0.0) return n;
  return 0;
}

}  // namespace

IgrfModel IgrfModel::from_file(const std::string& path) {
  return from_text(read_file_text(path, "coefficient file"), path);
}

IgrfModel IgrfModel::from_text(std::string_view text, const std::string& label) {
  TableParser parser(label);
  IgrfModel model;
  model.source_ = label;

  bool have_header = false;
  int line_number = 0;
  std::size_t column_count = 0;  // numbers per data row: epochs + SV
  std::array<bool, IgrfSnapshot::kCoefficientCount> seen_g{}, seen_h{};
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto tokens = split_whitespace(line);
    if (tokens.empty() || tokens[0].front() == '#') continue;

    if (!have_header) {
      if (tokens[0] == "c/s") continue;  // the model-type row (IGRF / DGRF / SV)
      parser.header(line, line_number, model.epochs_, model.valid_until_);
      have_header = true;
      column_count = model.epochs_.size() + 1;
      model.g_.assign(model.epochs_.size(), Coefficients{});
      model.h_.assign(model.epochs_.size(), Coefficients{});
      continue;
    }

    const bool is_g = tokens[0] == "g";
    if (!is_g && tokens[0] != "h")
      parser.fail(line_number, "column 1", fmt::format("expected 'g' or 'h', found '{}'", tokens[0]));
    if (tokens.size() < 3) parser.fail(line_number, "", "row too short: expected 'g|h n m' and the values");
    int n = 0, m = 0;
    if (!parse_int(tokens[1], n) || n < 1 || n > kIgrfMaxDegree)
      parser.fail(line_number, "column 2 (n)",
                  fmt::format("degree '{}' is not an integer from 1 to {}", tokens[1], kIgrfMaxDegree));
    if (!parse_int(tokens[2], m) || m < 0 || m > n)
      parser.fail(line_number, "column 3 (m)", fmt::format("order '{}' is not an integer from 0 to {}", tokens[2], n));
    if (!is_g && m == 0) parser.fail(line_number, "column 3 (m)", "there is no h coefficient of order 0");
    if (tokens.size() - 3 != column_count)
      parser.fail(line_number, "",
                  fmt::format("expected {} values after '{} {} {}' ({} epochs and the SV), found {}", column_count,
                              tokens[0], n, m, column_count - 1, tokens.size() - 3));
    const int k = IgrfSnapshot::index(n, m);
    auto& seen = is_g ? seen_g : seen_h;
    if (seen[static_cast<std::size_t>(k)])
      parser.fail(line_number, "", fmt::format("coefficient {}({},{}) appears twice", tokens[0], n, m));
    seen[static_cast<std::size_t>(k)] = true;
    for (std::size_t j = 0; j < column_count; ++j) {
      double value = 0.0;
      if (!parse_double(tokens[3 + j], value)) {
        const std::string what = j + 1 < column_count ? fmt::format("{:.1f}", model.epochs_[j]) : std::string("SV");
        parser.fail(line_number, fmt::format("column {} ({})", 4 + j, what),
                    fmt::format("'{}' is not a number", tokens[3 + j]));
      }
      auto& target = j + 1 < column_count ? (is_g ? model.g_[j] : model.h_[j]) : (is_g ? model.g_sv_ : model.h_sv_);
      target[static_cast<std::size_t>(k)] = value;
    }
    model.max_degree_ = std::max(model.max_degree_, n);
  }

  if (!have_header) parser.fail(0, "", "no header row 'g/h n m <epochs> <SV span>' found (empty or not an IGRF table)");
  if (model.max_degree_ == 0) parser.fail(0, "", "the table has no coefficient rows");
  for (int n = 1; n <= model.max_degree_; ++n)
    for (int m = 0; m <= n; ++m) {
      const auto k = static_cast<std::size_t>(IgrfSnapshot::index(n, m));
      if (!seen_g[k]) parser.fail(0, "", fmt::format("coefficient g({},{}) is missing", n, m));
      if (m > 0 && !seen_h[k]) parser.fail(0, "", fmt::format("coefficient h({},{}) is missing", n, m));
    }
  for (std::size_t i = 0; i < model.epochs_.size(); ++i)
    model.degree_at_epoch_.push_back(highest_nonzero_degree(model.g_[i], model.h_[i], model.max_degree_));
  model.degree_sv_ = highest_nonzero_degree(model.g_sv_, model.h_sv_, model.max_degree_);
  return model;
}

const IgrfModel& IgrfModel::igrf14() {
  static const IgrfModel model = from_file(data_file(kIgrf14DataFile));
  return model;
}

void IgrfModel::check_date(double decimal_year, const InputLocation& where, const std::string& label) const {
  if (decimal_year >= valid_from() && decimal_year <= valid_until()) return;
  throw InputError(where, fmt::format("{} is outside the years of the field model, {:.1f}-{:.1f} (decimal year {:.3f})",
                                      label, valid_from(), valid_until(), decimal_year));
}

IgrfSnapshot IgrfModel::at(double decimal_year) const {
  if (!(decimal_year >= valid_from() && decimal_year <= valid_until()))
    throw InputError(InputLocation{source_, 0, ""},
                     fmt::format("date {} (decimal year) is outside the model's range {:.1f}-{:.1f}", decimal_year,
                                 valid_from(), valid_until()));
  IgrfSnapshot snap;
  snap.decimal_year_ = decimal_year;
  const std::size_t count = static_cast<std::size_t>(IgrfSnapshot::index(max_degree_, max_degree_) + 1);
  if (decimal_year >= epochs_.back()) {
    const std::size_t last = epochs_.size() - 1;
    const double dt = decimal_year - epochs_.back();
    for (std::size_t k = 0; k < count; ++k) {
      snap.g_[k] = g_[last][k] + dt * g_sv_[k];
      snap.h_[k] = h_[last][k] + dt * h_sv_[k];
    }
    snap.degree_ = std::max(degree_at_epoch_[last], degree_sv_);
  } else {
    // The interval [epochs_[i], epochs_[i+1]) containing the date.
    const auto upper = std::upper_bound(epochs_.begin(), epochs_.end(), decimal_year);
    const std::size_t i = static_cast<std::size_t>(upper - epochs_.begin()) - 1;
    const double w = (decimal_year - epochs_[i]) / (epochs_[i + 1] - epochs_[i]);
    for (std::size_t k = 0; k < count; ++k) {
      snap.g_[k] = g_[i][k] + w * (g_[i + 1][k] - g_[i][k]);
      snap.h_[k] = h_[i][k] + w * (h_[i + 1][k] - h_[i][k]);
    }
    snap.degree_ = std::max(degree_at_epoch_[i], degree_at_epoch_[i + 1]);
  }
  return snap;
}

}  // namespace magrec
