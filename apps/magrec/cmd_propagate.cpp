// `magrec propagate --tle FILE --start T --stop T --step S`: SGP4 ephemeris as CSV.
//
// Columns: time (ISO-8601 UTC), x,y,z [km] and vx,vy,vz [km/s] in TEME, and lat,lon [deg]
// (WGS-84 geodetic, east longitude) and alt [km above the WGS-84 ellipsoid], from the Greenwich
// position r_G = Mᵀ r_TEME with M = greenwich_to_teme(t) (GMST IAU-82, UT1 = UTC, docs/design.md §2.1).
// The TLE set nearest the middle of [start, stop] is used. Output goes to stdout or, atomically
// (temporary file in the same directory, then rename), to --out.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "command.hpp"
#include "magrec/core/error.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/frames/geodetic.hpp"
#include "magrec/frames/teme_greenwich.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec::cli {
namespace {

constexpr std::int64_t kMaxRows = 10'000'000;
constexpr double kEpochWarnDays = 3.0;

struct PropagateArgs {
  std::string tle;
  std::string start, stop;
  double step_s = 0.0;
  std::string format = "csv";
  std::string gravity = "wgs72";
  std::string opsmode = "i";
  std::string out;
  bool no_field = false;
};

UtcInstant parse_time_option(const std::string& text, const char* option) {
  try {
    return UtcInstant::parse(text);
  } catch (const InputError& e) {
    throw InputError(InputLocation{"", 0, option}, fmt::format("cannot read the time '{}': {}", text, e.description()));
  }
}

// Where the rows go: stdout, or a temporary file renamed over --out when everything is written.
class CsvSink {
 public:
  explicit CsvSink(const std::string& out_path) : path_(out_path) {
    if (path_.empty()) {
      file_ = stdout;
      return;
    }
    const std::filesystem::path target(path_);
    const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
    temp_ = (dir / ("." + target.filename().string() + ".tmpXXXXXX")).string();
    const int fd = mkstemp(temp_.data());
    if (fd < 0) fail_errno("cannot create a file here");
    file_ = fdopen(fd, "w");
    if (file_ == nullptr) fail_errno("cannot open the output file");
  }
  CsvSink(const CsvSink&) = delete;
  CsvSink& operator=(const CsvSink&) = delete;
  ~CsvSink() {
    if (!path_.empty() && file_ != nullptr) {  // not committed: an error happened
      std::fclose(file_);
      std::remove(temp_.c_str());
    }
  }

  void write(const fmt::memory_buffer& buffer) {
    if (std::fwrite(buffer.data(), 1, buffer.size(), file_) != buffer.size()) fail_errno("write failed");
  }

  void commit() {
    if (std::fflush(file_) != 0) fail_errno("write failed");
    if (path_.empty()) return;
    std::FILE* f = file_;
    file_ = nullptr;
    if (std::fclose(f) != 0) {
      std::remove(temp_.c_str());
      fail_errno("cannot close the output file");
    }
    std::filesystem::permissions(temp_, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                                            std::filesystem::perms::group_read | std::filesystem::perms::others_read);
    if (std::rename(temp_.c_str(), path_.c_str()) != 0) {
      const int err = errno;
      std::remove(temp_.c_str());
      throw InputError(InputLocation{path_, 0, "--out"},
                       fmt::format("cannot rename into place: {}", std::strerror(err)));
    }
  }

 private:
  [[noreturn]] void fail_errno(const char* what) const {
    throw InputError(InputLocation{path_.empty() ? "<stdout>" : path_, 0, "--out"},
                     fmt::format("{}: {}", what, std::strerror(errno)));
  }

  std::string path_, temp_;
  std::FILE* file_ = nullptr;
};

void run_propagate(const PropagateArgs& args) {
  const UtcInstant start = parse_time_option(args.start, "--start");
  const UtcInstant stop = parse_time_option(args.stop, "--stop");
  if (!std::isfinite(args.step_s) || !(args.step_s > 0.0))
    throw InputError(InputLocation{"", 0, "--step"},
                     fmt::format("the step must be a positive number of seconds, got {}", args.step_s));
  if (stop < start)
    throw InputError(InputLocation{"", 0, "--stop"},
                     fmt::format("stop {} is before start {}", stop.iso8601(3), start.iso8601(3)));
  const double step_ns_real = std::round(args.step_s * 1e9);
  if (step_ns_real < 1.0)
    throw InputError(InputLocation{"", 0, "--step"}, fmt::format("the step {} s is below 1 ns", args.step_s));
  const std::int64_t span_ns = stop.ns_since_2000() - start.ns_since_2000();
  const double rows_real = std::floor(static_cast<double>(span_ns) / step_ns_real) + 1.0;
  if (rows_real > static_cast<double>(kMaxRows))
    throw InputError(InputLocation{"", 0, "--step"},
                     fmt::format("{:.0f} rows requested ({} s from start to stop at a {} s step); at most {} rows are "
                                 "allowed: use a larger step or a shorter interval",
                                 rows_real, static_cast<double>(span_ns) * 1e-9, args.step_s, kMaxRows));
  // A step longer than the interval gives the single row at start.
  const std::int64_t step_ns =
      step_ns_real > static_cast<double>(span_ns) ? 1 : static_cast<std::int64_t>(step_ns_real);
  const std::int64_t rows = step_ns_real > static_cast<double>(span_ns) ? 1 : span_ns / step_ns + 1;

  const std::vector<Tle> sets = read_tle_file(args.tle);
  const UtcInstant middle = UtcInstant::from_ns_since_2000(start.ns_since_2000() + span_ns / 2);
  const Tle& tle = nearest_tle(sets, middle);
  double epoch_gap_days = 0.0;  // distance of the epoch from the interval
  if (tle.epoch < start) epoch_gap_days = start.seconds_since(tle.epoch) / 86400.0;
  if (tle.epoch > stop) epoch_gap_days = tle.epoch.seconds_since(stop) / 86400.0;
  if (!global_options().quiet) {
    fmt::print(stderr, "magrec propagate: using TLE {}{} (line {} of {}), epoch {}\n", tle.catalog_number,
               tle.name.empty() ? "" : " " + tle.name, tle.line_number, tle.source, tle.epoch.iso8601(3));
    if (epoch_gap_days > kEpochWarnDays)
      fmt::print(stderr,
                 "magrec propagate: warning: the TLE epoch is {:.1f} days from the requested interval "
                 "(more than {:.0f}); SGP4 accuracy degrades with age\n",
                 epoch_gap_days, kEpochWarnDays);
  }
  const Sgp4 sgp4(tle, parse_gravity_model(args.gravity, InputLocation{"", 0, "--gravity"}),
                  parse_opsmode(args.opsmode, InputLocation{"", 0, "--opsmode"}));
  const IgrfModel* field = args.no_field ? nullptr : &IgrfModel::igrf14();

  // Times with 3 decimals unless the grid has sub-millisecond parts.
  const auto sub = [](std::int64_t ns, std::int64_t unit) { return ((ns % unit) + unit) % unit != 0; };
  int time_decimals = 3;
  const std::int64_t grid_step_ns = rows > 1 ? step_ns : 0;
  if (sub(start.ns_since_2000(), 1'000'000) || sub(grid_step_ns, 1'000'000)) time_decimals = 6;
  if (sub(start.ns_since_2000(), 1'000) || sub(grid_step_ns, 1'000)) time_decimals = 9;

  CsvSink sink(args.out);
  fmt::memory_buffer buffer;
  fmt::format_to(std::back_inserter(buffer), "time,x,y,z,vx,vy,vz,lat,lon,alt{}\n",
                 field != nullptr ? ",bx,by,bz,bn,be,bd" : "");
  for (std::int64_t k = 0; k < rows; ++k) {
    const UtcInstant t = UtcInstant::from_ns_since_2000(start.ns_since_2000() + k * step_ns);
    TemeState s;
    try {
      s = sgp4.propagate(t);
    } catch (const Sgp4Error& e) {
      sink.write(buffer);  // rows before the failure still reach stdout (not --out: nothing is renamed)
      if (args.out.empty()) std::fflush(stdout);
      throw Sgp4Error(e.code(), e.minutes_since_epoch(),
                      fmt::format("propagation stopped at {} (SGP4 error code {}): {}", t.iso8601(time_decimals),
                                  e.code(), e.what()));
    }
    const Eigen::Matrix3d greenwich_to_teme_matrix = greenwich_to_teme(t);
    const Eigen::Vector3d r_greenwich_km = greenwich_to_teme_matrix.transpose() * s.r_km;
    const GeodeticPoint g = greenwich_to_geodetic(r_greenwich_km);
    fmt::format_to(std::back_inserter(buffer), "{},{:.6f},{:.6f},{:.6f},{:.9f},{:.9f},{:.9f},{:.6f},{:.6f},{:.6f}",
                   t.iso8601(time_decimals), s.r_km.x(), s.r_km.y(), s.r_km.z(), s.v_km_s.x(), s.v_km_s.y(),
                   s.v_km_s.z(), g.latitude_rad * kDegPerRad, g.longitude_rad * kDegPerRad, g.height_km);
    if (field != nullptr) {
      // IGRF in TEME (Greenwich components rotated by GMST) and in geodetic north/east/down.
      const IgrfSnapshot snapshot = field->at(t.decimal_year());
      const Eigen::Vector3d b_teme_nT = greenwich_to_teme_matrix * snapshot.field_greenwich_nT(r_greenwich_km);
      const LocalField ned = snapshot.field_geodetic(g);
      fmt::format_to(std::back_inserter(buffer), ",{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f}", b_teme_nT.x(),
                     b_teme_nT.y(), b_teme_nT.z(), ned.x_nT, ned.y_nT, ned.z_nT);
    }
    buffer.push_back('\n');
    if (buffer.size() > (1u << 20)) {
      sink.write(buffer);
      buffer.clear();
    }
  }
  sink.write(buffer);
  sink.commit();
}

void setup_propagate(CLI::App& app) {
  auto args = std::make_shared<PropagateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "propagate", "SGP4 ephemeris of a TLE as CSV: TEME position/velocity and WGS-84 latitude/longitude/altitude");
  cmd->add_option("--tle", args->tle,
                  "TLE file (2- or 3-line sets; the set nearest the middle of the interval is used)")
      ->required();
  cmd->add_option("--start", args->start, "First time, ISO-8601 UTC (e.g. 2013-05-16T12:00:00Z)")->required();
  cmd->add_option("--stop", args->stop, "Last time, ISO-8601 UTC (included when on the step grid)")->required();
  cmd->add_option("--step", args->step_s, "Step in seconds (> 0)")->required();
  cmd->add_option("--format", args->format, "Output format")->check(CLI::IsMember({"csv"}))->capture_default_str();
  cmd->add_option("--gravity", args->gravity, "SGP4 gravity constants")
      ->check(CLI::IsMember({"wgs72", "wgs84", "wgs72old"}))
      ->capture_default_str();
  cmd->add_option("--opsmode", args->opsmode, "SGP4 operation mode: i (improved) or a (AFSPC)")
      ->check(CLI::IsMember({"i", "a"}))
      ->capture_default_str();
  cmd->add_option("--out", args->out, "Output CSV file (default: standard output)");
  cmd->add_flag("--no-field", args->no_field, "Omit the IGRF-14 field columns (e.g. for dates outside 1900-2030)");
  cmd->footer(
      "Columns: time,x,y,z,vx,vy,vz (TEME, km, km/s),lat,lon,alt (WGS-84 geodetic, deg, deg, km),\n"
      "bx,by,bz (IGRF-14 field, TEME, nT),bn,be,bd (the same field in geodetic north/east/down, nT).\n"
      "Example:\n  magrec propagate --tle examples/aist-2013-05-16/satellite-synthetic.tle --start "
      "2013-05-16T12:00:00Z "
      "--stop 2013-05-16T13:36:00Z --step 60");
  cmd->callback([args] { run_propagate(*args); });
}

}  // namespace

MAGREC_COMMAND(10, setup_propagate);

}  // namespace magrec::cli
