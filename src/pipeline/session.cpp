// Session: the measurements of one window, its orbit and field, and every input check of
// `magrec fit` (pipeline/session.hpp).
#include "magrec/pipeline/session.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/robust_stats.hpp"
#include "magrec/core/sha256.hpp"
#include "magrec/environment/field_scale.hpp"

namespace magrec {
namespace {

// The measured magnitude against IGRF's: a factor of ~1e-9, 1e-5 or 1e-3 is a unit error.
void check_session_field_units(const MeasurementSeries& m, const SessionEnvironment& env,
                               const std::vector<double>& t_s) {
  std::vector<double> measured, model;
  for (std::size_t n = 0; n < t_s.size(); ++n) {
    Eigen::Vector3d r, h;
    env.evaluate(t_s[n], r, h);
    measured.push_back(m.h_device_nT.col(static_cast<Eigen::Index>(n)).norm());
    model.push_back(h.norm());
  }
  const double measured_median = median_of(measured), model_median = median_of(model);
  const double ratio = measured_median / model_median;
  if (ratio > 0.1 && ratio < 10.0) return;
  std::string guess;
  if (ratio > 3e-10 && ratio < 3e-9) guess = " — the values look like tesla; give nT";
  else if (ratio > 3e-6 && ratio < 3e-5) guess = " — the values look like gauss; give nT (1 G = 1e5 nT)";
  else if (ratio > 3e-4 && ratio < 3e-3) guess = " — the values look like microtesla; give nT (1 uT = 1000 nT)";
  else if (ratio > 3e-3 && ratio < 3e-2) guess = " — the values look like milligauss; give nT (1 mG = 100 nT)";
  else if (ratio > 300 && ratio < 3000) guess = " — the values look like picotesla; give nT";
  throw InputError(InputLocation{m.source, 0, "h1,h2,h3"},
                   fmt::format("the measured field magnitude (median {:.4g}) is {:.3g} times IGRF's along the orbit "
                               "(median {:.0f} nT){}",
                               measured_median, ratio, model_median, guess));
}

}  // namespace

SessionInputFile describe_input_file(const std::string& role, const std::string& path) {
  const std::string bytes = read_file_text(path, role == "tle" ? "TLE file" : role + " file");
  return SessionInputFile{role, path, bytes.size(), sha256_hex(bytes)};
}

Session Session::from_files(const std::string& measurements_path, const std::string& tle_path,
                            const FitConfig& config) {
  const GyroReadOptions& gyro_read = config.gyro;
  if (config.gyro_file.empty() && (!gyro_read.columns.empty() || !gyro_read.unit.empty() || gyro_read.time_format))
    throw InputError(InputLocation{!gyro_read.columns.empty() ? gyro_read.columns_source
                                   : !gyro_read.unit.empty()  ? gyro_read.unit_source
                                                              : std::string("gyro time format"),
                                   0, ""},
                     "describes a gyro file, but none is given: add --gyro FILE (or [gyro] file)");
  // Each file read once: parsed and fingerprinted from the same bytes.
  const std::string measurements_text = read_file_text(measurements_path, "measurements file");
  const std::string tle_text = read_file_text(tle_path, "TLE file");
  MeasurementsReadOptions read = config.input;
  for (const std::string& name : config.bias.columns)
    if (std::find(read.extra_columns.begin(), read.extra_columns.end(), name) == read.extra_columns.end())
      read.extra_columns.push_back(name);
  MeasurementSeries all = parse_measurements_csv(measurements_text, measurements_path, read);
  Session s = from_series(std::move(all), parse_tle_text(tle_text, tle_path), config, tle_path);
  s.inputs_ = {{"measurements", measurements_path, measurements_text.size(), sha256_hex(measurements_text)},
               {"tle", tle_path, tle_text.size(), sha256_hex(tle_text)}};
  if (!config.gyro_file.empty()) {
    // The gyro often lives in the magnetometer's own file: its bytes are read once then.
    const bool same = std::filesystem::path(config.gyro_file).lexically_normal() ==
                      std::filesystem::path(measurements_path).lexically_normal();
    const std::string gyro_text = same ? measurements_text : read_file_text(config.gyro_file, "gyro file");
    s.set_gyro(parse_gyro_csv(gyro_text, config.gyro_file, config.gyro, config.input.time_format));
    s.inputs_.push_back(
        {"gyro", config.gyro_file, gyro_text.size(), same ? s.inputs_.front().sha256 : sha256_hex(gyro_text)});
  }
  return s;
}

void Session::set_gyro(GyroSeries all) {
  const UtcInstant& first = window_.time.front();
  const UtcInstant& last = window_.time.back();
  SessionGyro g;
  g.source = all.source;
  g.samples_read = all.size();
  std::vector<Eigen::Index> kept;
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (all.time[k] < first || last < all.time[k]) continue;
    kept.push_back(static_cast<Eigen::Index>(k));
    g.time.push_back(all.time[k]);
    g.t_s.push_back(all.time[k].seconds_since(first));
    if (k < all.line.size()) g.line.push_back(all.line[k]);
  }
  if (kept.size() < 2) {
    const std::string span = all.time.empty()
                                 ? std::string("none")
                                 : fmt::format("{} .. {}", all.time.front().iso8601(3), all.time.back().iso8601(3));
    throw InputError(
        InputLocation{all.source, 0, "time"},
        fmt::format("{} of the gyro's {} samples ({}) {} inside the fitted window {} .. {}: the gyro file "
                    "does not cover the session",
                    kept.size(), all.size(), span, kept.size() == 1 ? "is" : "are", first.iso8601(3), last.iso8601(3)));
  }
  g.omega_device_rad_s.resize(3, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k)
    g.omega_device_rad_s.col(static_cast<Eigen::Index>(k)) = all.omega_device_rad_s.col(kept[k]);
  // A gyro no CubeSat carries (> 100 rad/s ≈ 5700 deg/s) is a unit error: deg/s read as rad/s.
  constexpr double kAbsurd_rad_s = 100.0;
  for (Eigen::Index k = 0; k < g.omega_device_rad_s.cols(); ++k) {
    const double peak = g.omega_device_rad_s.col(k).cwiseAbs().maxCoeff();
    const auto index = static_cast<std::size_t>(k);
    if (peak > kAbsurd_rad_s)
      throw InputError(InputLocation{all.source, index < g.line.size() ? g.line[index] : 0, "w1,w2,w3"},
                       fmt::format("a rate of {:.4g} rad/s ({:.4g} deg/s) is beyond any gyro's range: is the unit "
                                   "right (--gyro-units deg/s or rad/s)?",
                                   peak, peak * kDegPerRad));
  }
  for (const std::string& w : all.warnings) warnings_.push_back(w);
  gyro_ = std::move(g);
}

int Session::line_of(std::size_t index) const {
  const std::size_t row = first_row_ + index;
  return row < lines_.size() ? lines_[row] : 0;
}

Session Session::from_series(MeasurementSeries all, const std::vector<Tle>& sets, const FitConfig& config,
                             const std::string& tle_source) {
  Session s;
  s.warnings_ = all.warnings;
  s.tle_source_ = tle_source;
  if (all.time.size() != static_cast<std::size_t>(all.h_device_nT.cols()))
    throw InputError(InputLocation{all.source, 0, "h1,h2,h3"},
                     fmt::format("{} times but {} field vectors", all.time.size(), all.h_device_nT.cols()));
  for (std::size_t k = 1; k < all.time.size(); ++k)
    if (!(all.time[k].seconds_since(all.time[k - 1]) > 0.0))
      throw InputError(InputLocation{all.source, k < all.line.size() ? all.line[k] : 0, "time"},
                       fmt::format("{} does not follow {}: the times must increase", all.time[k].iso8601(3),
                                   all.time[k - 1].iso8601(3)));

  // The window [from, to].
  const IndexRange range =
      select_interval(all.time, config.from ? &*config.from : nullptr, config.to ? &*config.to : nullptr);
  s.first_row_ = range.begin;
  MeasurementSeries& m = s.window_;
  m.source = all.source;
  m.time.assign(all.time.begin() + static_cast<std::ptrdiff_t>(range.begin),
                all.time.begin() + static_cast<std::ptrdiff_t>(range.end));
  m.h_device_nT = all.h_device_nT.middleCols(static_cast<Eigen::Index>(range.begin),
                                             static_cast<Eigen::Index>(range.end - range.begin));
  for (const auto& [name, values] : all.extra)
    m.extra[name].assign(values.begin() + static_cast<std::ptrdiff_t>(range.begin),
                         values.begin() + static_cast<std::ptrdiff_t>(range.end));
  {
    const std::array<bool, kNumFitParameters> fixed =
        fit_fixed_mask(config.options.fixed, config.options.torque_axis, config.options.torque_rate);
    check_enough_measurements(all, m.size(), config.from.has_value() || config.to.has_value(),
                              static_cast<int>(std::count(fixed.begin(), fixed.end(), false)));
  }
  s.lines_ = std::move(all.line);
  m.line.assign(s.lines_.begin() + static_cast<std::ptrdiff_t>(std::min(range.begin, s.lines_.size())),
                s.lines_.begin() + static_cast<std::ptrdiff_t>(std::min(range.end, s.lines_.size())));
  // A gap of days inside one session is a clock jump, not telemetry: refuse it before it is
  // mistaken for an orbit problem.
  for (std::size_t k = 1; k < m.size(); ++k) {
    const double gap_s = m.time[k].seconds_since(m.time[k - 1]);
    if (gap_s > 86400.0)
      throw InputError(InputLocation{m.source, s.line_of(k), "time"},
                       fmt::format("the times jump by {:.1f} days (a gap of {} to {}): a clock jump, or two sessions "
                                   "in one file; fit them separately with --from/--to",
                                   gap_s / 86400.0, m.time[k - 1].iso8601(3), m.time[k].iso8601(3)));
  }
  // A value no magnetometer reads (> 1e8 nT = 0.1 T) is a corrupted row, not an outlier to
  // down-weight: refuse the file, naming the line.
  constexpr double kAbsurd_nT = 1e8;
  for (Eigen::Index k = 0; k < m.h_device_nT.cols(); ++k) {
    const double peak = m.h_device_nT.col(k).cwiseAbs().maxCoeff();
    if (peak > kAbsurd_nT)
      throw InputError(InputLocation{m.source, s.line_of(static_cast<std::size_t>(k)), "h1,h2,h3"},
                       fmt::format("a component of {:.4g} nT is beyond any magnetometer's range (|h| > {:.0e} nT): "
                                   "a corrupted row; remove it or fix its value",
                                   peak, kAbsurd_nT));
  }
  const UtcInstant t1 = m.time.front();
  for (const UtcInstant& t : m.time) s.t_s_.push_back(t.seconds_since(t1));
  const double span_s = s.t_s_.back();

  // The orbit: the element set nearest the middle of the session.
  const UtcInstant middle = t1.plus_seconds(0.5 * span_s);
  const std::vector<Tle> object = select_tle_object(sets, config.orbit, tle_source);
  s.tle_ = nearest_tle(object, middle);
  s.tle_age_days_ = std::abs(middle.seconds_since(s.tle_.epoch)) / 86400.0;
  if (s.tle_age_days_ > 30.0)
    throw InputError(InputLocation{tle_source, s.tle_.line_number, "epoch"},
                     fmt::format("the nearest element set (epoch {}) is {:.1f} days from the session; SGP4 is not "
                                 "meaningful that far (get elements within a few days)",
                                 s.tle_.epoch.iso8601(3), s.tle_age_days_));
  if (s.tle_age_days_ > 3.0)
    s.warnings_.push_back(fmt::format("TLE epoch {} is {:.1f} days from the middle of the session (more than 3 days)",
                                      s.tle_.epoch.iso8601(0), s.tle_age_days_));

  // The field.
  if (!config.igrf_coefficients.empty())
    s.field_owned_ = std::make_shared<const IgrfModel>(IgrfModel::from_file(config.igrf_coefficients));
  s.field_ = s.field_owned_ ? s.field_owned_.get() : &IgrfModel::igrf14();
  for (const std::size_t k : {std::size_t{0}, m.size() - 1})
    s.field_->check_date(m.time[k].decimal_year(), InputLocation{m.source, s.line_of(k), "time"},
                         fmt::format("the measurement time {}", m.time[k].iso8601(3)));
  SessionEnvironmentOptions env_options;
  env_options.dut1_s = config.dut1_s;
  s.environment_ = std::make_shared<SessionEnvironment>(Sgp4(s.tle_, config.gravity, config.opsmode), *s.field_, t1,
                                                        std::max(span_s, 1.0), env_options);
  check_session_field_units(m, *s.environment_, s.t_s_);
  if (const auto w = field_scale_warning(measure_field_scale(m.h_device_nT, *s.environment_, s.t_s_), m.source))
    s.warnings_.push_back(*w);
  return s;
}

}  // namespace magrec
