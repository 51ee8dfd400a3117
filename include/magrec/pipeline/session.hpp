// Session: one pass of measurements made ready for a fit — the samples inside the window, the
// element set nearest their middle, the orbit and IGRF field along them — with every input check
// that `magrec fit` makes (too few samples, clock jumps, a TLE too far from the session, dates
// outside IGRF, field units, absurd values, the scale-error test) and the warnings it gives.
//
// The top layer of the library (docs/design.md §5): the CLI, the Python module and `magrec batch`
// build their sessions here, so that all three refuse and warn with the same words.
//
// A session may carry an onboard gyro's rates (FitConfig::gyro_file), for the check of the fitted
// motion against them (estimate/gyro_check.hpp); only the gyro samples inside the window are kept.
//
// Units: times in s since t1 (the first sample in the window), field in nT, rates in rad/s (both
// device frame D).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/gyro_csv.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {

// An input file as report.json records it.
struct SessionInputFile {
  std::string role;  // "measurements", "tle", "gyro", "config", "initial"
  std::string path;
  std::size_t bytes = 0;
  std::string sha256;  // lower-case hex
};
// The record of a file read now (throws InputError when it cannot be read).
SessionInputFile describe_input_file(const std::string& role, const std::string& path);

// The gyro samples of a session: those inside its window [t1, tN].
struct SessionGyro {
  std::string source;                   // the gyro file, for messages and the report
  std::vector<UtcInstant> time;         // strictly increasing, in [t1, tN]
  std::vector<double> t_s;              // s since the session's t1
  Eigen::Matrix3Xd omega_device_rad_s;  // 3 x M, rad/s, device frame D
  std::vector<int> line;                // file line of each sample (empty when built without lines)
  std::size_t samples_read = 0;         // in the whole file
};

class Session {
 public:
  // Reads the measurements (with config.input's dialect options) and the TLE file (config.orbit
  // selects the object), then as from_series(); and the gyro file when config.gyro_file is given
  // (with config.gyro's options; see set_gyro()).
  static Session from_files(const std::string& measurements_path, const std::string& tle_path, const FitConfig& config);
  // A session from measurements already in memory (`all.line` may be empty: messages then give
  // line 0) and the element sets of one satellite or a catalogue (`tle_source` names them).
  // Uses config.from/to, config.orbit, the IGRF table, the SGP4 constants and dut1.
  static Session from_series(MeasurementSeries all, const std::vector<Tle>& sets, const FitConfig& config,
                             const std::string& tle_source);

  const MeasurementSeries& measurements() const { return window_; }  // the samples inside [from, to]
  const std::vector<double>& t_s() const { return t_s_; }            // s since t1, per sample
  const UtcInstant& t1() const { return window_.time.front(); }
  const Tle& tle() const { return tle_; }
  const std::string& tle_source() const { return tle_source_; }
  double tle_age_days() const { return tle_age_days_; }  // |middle of the session − TLE epoch|
  const IgrfModel& field() const { return *field_; }
  std::shared_ptr<SessionEnvironment> environment() const { return environment_; }
  // Every warning of reading and checking, in the order they arose.
  const std::vector<std::string>& warnings() const { return warnings_; }
  // The input file's line of sample `index` of the window (0 when built without lines).
  int line_of(std::size_t index) const;
  // The files the session was read from (none for from_series), with their SHA-256.
  const std::vector<SessionInputFile>& inputs() const { return inputs_; }
  // The window's first sample as an index into the samples read.
  std::size_t first_row() const { return first_row_; }
  // The gyro samples inside the window, when the session has a gyro.
  const std::optional<SessionGyro>& gyro() const { return gyro_; }
  // Keeps the samples of `all` inside [t1, tN] as the session's gyro (and its warnings). Throws
  // InputError naming all.source when fewer than 2 are inside: the file does not cover the window.
  void set_gyro(GyroSeries all);

 private:
  Session() = default;
  MeasurementSeries window_;
  std::vector<int> lines_;  // of every sample read
  std::size_t first_row_ = 0;
  std::vector<double> t_s_;
  Tle tle_;
  std::string tle_source_;
  double tle_age_days_ = 0.0;
  std::shared_ptr<const IgrfModel> field_owned_;  // another coefficient table, when one is given
  const IgrfModel* field_ = nullptr;
  std::shared_ptr<SessionEnvironment> environment_;
  std::vector<std::string> warnings_;
  std::vector<SessionInputFile> inputs_;
  std::optional<SessionGyro> gyro_;
};

}  // namespace magrec
