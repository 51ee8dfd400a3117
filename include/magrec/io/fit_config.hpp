// FIT.toml: the options of `magrec fit` in a file (command-line options override it).
//
//   [fit]
//   max_iterations = 200
//   threads = 2
//   seed = 1
//   fix = "lambda=1.2,alpha=0"      # or a table: [fit.fix] lambda = 1.2, alpha = 0
//   from = "2013-05-16T20:30:00Z"   # optional sub-interval
//   to = "2013-05-16T23:00:00Z"
//   robust_loss = "none"            # "none" | "huber" | "cauchy"
//   robust_scale_nT = 2000.0
//   calibration = "auto"            # "auto" (the default rule) | "none" | "scale" | "symmetric" | "full"
//   bias_drift = false              # estimate a linear drift of the bias [nT/s]
//   torque_axis = 2                 # estimate a constant body torque about axis 1, 2 or 3 (epsilon)
//   torque_rate = false             # with torque_axis: also its linear change in time (epsilon_rate)
//   inertia_kg_m2 = 0.035           # I1 [kg m^2]: report I2, I3, the dipole and the torque in SI,
//                                   # allow fix m1..m3 [A m^2]; [I1, I2, I3] also fixes lambda and mu
//   [bias]                          # what the magnetometer bias follows besides a constant (and drift)
//   regressors = ["sun2", "sun3"]   # columns of the measurements file (or "sun2,sun3")
//   eclipse = true                  # Earth-shadow indicator: a step at eclipse entry and exit
//   eclipse_relax_s = [600.0]       # and its first-order responses with these time constants [s]
//   [integrator]
//   relative_tolerance = 1e-11
//   absolute_tolerance = 1e-13
//   [environment]
//   dut1_s = 0.0                    # UT1 - UTC [s]
//   gravity = "wgs72"               # SGP4 constants: "wgs72" | "wgs72old" | "wgs84"
//   opsmode = "i"                   # SGP4 mode: "i" | "a"
//   igrf_coefficients = "path"      # another IAGA coefficient table
//   [input]                         # how to read the measurements file (as --columns, --units, ...)
//   columns = "time=utc,h1=mag_x,h2=mag_y,h3=mag_z"   # or a table [input.columns] time = "utc" ...
//   units = "mG"                    # nT | uT | mG | G | T
//   time_format = "unix"            # iso | unix
//   skip_bad_rows = true
//   [gyro]                          # an onboard gyro to check the reconstruction against (--gyro ...)
//   file = "gyro.csv"               # relative to this file's directory
//   columns = "time=utc,w1=acc_x,w2=acc_y,w3=acc_z"   # or a table [gyro.columns]
//   use = true                      # also fit to it, not only check against it (--use-gyro)
//   sigma_deg_s = 0.05              # its noise per axis (--gyro-sigma); omitted: estimated
//   units = "deg/s"                 # deg/s | rad/s (required unless the header says [deg/s])
//   time_format = "iso"             # iso | unix (default: as [input])
//   skip_bad_rows = false
//   [orbit]
//   norad = 52191                   # which object of a multi-object TLE file
//   name = "SUCHAI-3"
// Dates may be quoted strings or TOML date-times (from = 2013-05-16T20:30:00Z).
// Unknown keys are errors naming the key and line.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/physical_units.hpp"
#include "magrec/io/gyro_csv.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {

// Bias regressors (linear_terms.hpp) asked for by --bias-regressors, --bias-eclipse,
// --bias-eclipse-relax or FIT.toml's [bias]; made into series by pipeline/bias_regressors.hpp.
struct BiasRegressorConfig {
  std::vector<std::string> columns;     // of the measurements file (read as extra columns)
  bool eclipse = false;                 // 1 − illumination fraction (0 sunlit, 1 in the umbra)
  std::vector<double> eclipse_relax_s;  // first-order responses of that indicator [s]; implies eclipse
  bool empty() const { return columns.empty() && !eclipse && eclipse_relax_s.empty(); }
};

// "sun2,sun3" -> {"sun2", "sun3"}: names non-empty and distinct; InputError naming `source`.
std::vector<std::string> parse_bias_regressor_columns(std::string_view text, std::string_view source);
// "600,1800" -> {600, 1800}: each a time constant in [1, 1e7] s; InputError naming `source`.
std::vector<double> parse_relaxation_times(std::string_view text, std::string_view source);

struct FitConfig {
  FitOptions options;
  int threads = 2;         // [fit] threads: workers of the global search (a local fit uses one)
  std::uint64_t seed = 1;  // [fit] seed: the global search's deterministic choices
  std::optional<UtcInstant> from, to;
  std::optional<Calibration> calibration;  // nullopt: chosen from the data (fit_choosing_calibration)
  bool estimate_time_offset = false;       // also estimate the magnetometer's time-tag offset (time_offset.hpp)
  IntegratorOptions integrator;
  double dut1_s = 0.0;
  GravityModel gravity = GravityModel::kWgs72;
  OpsMode opsmode = OpsMode::kImproved;
  std::string igrf_coefficients;        // empty: the bundled IGRF-14
  MeasurementsReadOptions input;        // [input]
  std::string gyro_file;                // [gyro] file: "" for no gyro check
  GyroReadOptions gyro;                 // [gyro]
  bool use_gyro = false;                // [gyro] use / --use-gyro: the gyro as data too (gyro_fusion.hpp)
  double gyro_sigma_rad_s = 0.0;        // [gyro] sigma_deg_s / --gyro-sigma: its noise; 0: estimated
  TleSelector orbit;                    // [orbit]
  BiasRegressorConfig bias;             // [bias]
  std::optional<InertiaInput> inertia;  // [fit] inertia_kg_m2 / --inertia-kg-m2 (physical_units.hpp)
};

FitConfig parse_fit_config(const std::string& toml_text, const std::string& source);
FitConfig read_fit_config(const std::string& path);

// Names used on the command line and in FIT.toml.
RobustLoss parse_robust_loss(const std::string& name, const InputLocation& where);
// "auto" (nullopt) or a calibration mode's name.
std::optional<Calibration> parse_calibration_choice(const std::string& name, const InputLocation& where);
GravityModel parse_gravity_model(const std::string& name, const InputLocation& where);
OpsMode parse_opsmode(const std::string& name, const InputLocation& where);

}  // namespace magrec
