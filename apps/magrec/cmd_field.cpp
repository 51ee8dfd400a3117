// `magrec field`: the IGRF main field at one point and time, printed as X, Y, Z, F, H (nT) and
// declination D, inclination I (deg). Geodetic (WGS-84) input gives components in the local
// geodetic north/east/down frame; --geocentric input gives them in the local geocentric frame
// (X = -B_θ, Y = B_φ, Z = -B_r), as the official IGRF programs do.
#include <cmath>
#include <optional>
#include <string>

#include <fmt/format.h>

#include "command.hpp"
#include "magrec/core/error.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec::cli {
namespace {

struct FieldArgs {
  std::string time;
  std::optional<double> decimal_year;
  std::optional<double> lat_deg, lon_deg, alt_km, radius_km;
  bool geocentric = false;
  std::string coefficients;
};

double finite(const std::optional<double>& v, const char* option) {
  if (!v) throw InputError(InputLocation{"", 0, option}, "option is required");
  if (!std::isfinite(*v)) throw InputError(InputLocation{"", 0, option}, "value must be a finite number");
  return *v;
}

void run_field(const FieldArgs& args) {
  // Model first, so that a bad --coefficients file is reported before anything else.
  std::optional<IgrfModel> custom;
  if (!args.coefficients.empty()) custom = IgrfModel::from_file(args.coefficients);
  const IgrfModel& model = custom ? *custom : IgrfModel::igrf14();

  if (args.time.empty() == !args.decimal_year.has_value())
    throw InputError(InputLocation{"", 0, "--time"}, "give exactly one of --time T (ISO-8601 UTC) or --decimal-year Y");
  double year = 0.0;
  std::string time_label;
  if (args.decimal_year) {
    year = finite(args.decimal_year, "--decimal-year");
    time_label = "the date";  // check_date adds the decimal year
  } else {
    UtcInstant t;
    try {
      t = UtcInstant::parse(args.time);
    } catch (const InputError& e) {
      throw InputError(InputLocation{"", 0, "--time"}, e.description());
    }
    year = t.decimal_year();
    time_label = t.iso8601(3);
  }

  const double lat = finite(args.lat_deg, "--lat");
  const double lon = finite(args.lon_deg, "--lon");
  if (std::abs(lat) > 90.0)
    throw InputError(InputLocation{"", 0, "--lat"}, fmt::format("latitude {} is outside [-90, 90] deg", lat));
  model.check_date(year, InputLocation{"", 0, args.decimal_year ? "--decimal-year" : "--time"}, time_label);
  const IgrfSnapshot snap = model.at(year);

  LocalField b;
  std::string where, frame;
  if (args.geocentric) {
    if (args.alt_km)
      throw InputError(InputLocation{"", 0, "--alt"},
                       "with --geocentric give --radius KM (geocentric distance), not --alt");
    const double radius = finite(args.radius_km, "--radius");
    if (!(radius > 0.0)) throw InputError(InputLocation{"", 0, "--radius"}, "radius must be positive");
    b = snap.field_geocentric(radius, (90.0 - lat) * kRadPerDeg, lon * kRadPerDeg);
    where = fmt::format("geocentric latitude {:.6f} deg, longitude {:.6f} deg, radius {:.3f} km", lat, lon, radius);
    frame = "local geocentric north/east/down (X = -B_theta, Y = B_phi, Z = -B_r)";
  } else {
    if (args.radius_km)
      throw InputError(InputLocation{"", 0, "--radius"},
                       "--radius needs --geocentric; for geodetic input give --alt KM");
    const double alt = finite(args.alt_km, "--alt");
    if (alt < -1000.0)
      throw InputError(InputLocation{"", 0, "--alt"}, fmt::format("height {} km is below -1000 km", alt));
    b = snap.field_geodetic(GeodeticPoint{lat * kRadPerDeg, lon * kRadPerDeg, alt});
    where = fmt::format("geodetic latitude {:.6f} deg, longitude {:.6f} deg, height {:.3f} km (WGS-84)", lat, lon, alt);
    frame = "local geodetic north/east/down";
  }

  if (!global_options().quiet) {
    fmt::print("model      {}\n", model.source());
    fmt::print("time       {}\n", time_label);
    fmt::print("position   {}\n", where);
    fmt::print("frame      {}\n", frame);
  }
  fmt::print("X (north)        {:12.3f} nT\n", b.x_nT);
  fmt::print("Y (east)         {:12.3f} nT\n", b.y_nT);
  fmt::print("Z (down)         {:12.3f} nT\n", b.z_nT);
  fmt::print("F (total)        {:12.3f} nT\n", b.total_nT());
  fmt::print("H (horizontal)   {:12.3f} nT\n", b.horizontal_nT());
  fmt::print("D (declination)  {:12.4f} deg\n", b.declination_rad() / kRadPerDeg);
  fmt::print("I (inclination)  {:12.4f} deg\n", b.inclination_rad() / kRadPerDeg);
}

void setup_field(CLI::App& app) {
  auto args = std::make_shared<FieldArgs>();
  CLI::App* cmd = app.add_subcommand(
      "field",
      "IGRF main field at one point: X, Y, Z, F, H in nT and declination, inclination in deg.\n"
      "Default input is WGS-84 geodetic (--lat, --lon, --alt) with components in the local geodetic\n"
      "north/east/down frame. With --geocentric, --lat is the geocentric latitude and --radius the\n"
      "geocentric distance (km) replaces --alt; components are then in the local geocentric frame.\n"
      "The model is IGRF-14 (data/igrf14coeffs.txt, found via $MAGREC_DATA_DIR, <exe>/../share/magrec\n"
      "or the source tree) unless --coefficients names another table in the IAGA format (IGRF-13,\n"
      "IGRF-15, ...). Dates outside the table's range (IGRF-14: 1900.0-2030.0) are rejected.");
  cmd->add_option("--time", args->time, "UTC instant, ISO-8601 (e.g. 2020-01-01T00:00:00Z)");
  cmd->add_option("--decimal-year", args->decimal_year, "Date as a decimal year instead of --time (e.g. 2020.5)");
  cmd->add_option("--lat", args->lat_deg, "Latitude, deg (geodetic; geocentric with --geocentric)")->required();
  cmd->add_option("--lon", args->lon_deg, "East longitude, deg")->required();
  cmd->add_option("--alt", args->alt_km, "Height above the WGS-84 ellipsoid, km (geodetic input)");
  cmd->add_flag("--geocentric", args->geocentric, "Geocentric input: --lat geocentric latitude, --radius distance");
  cmd->add_option("--radius", args->radius_km, "Geocentric distance, km (with --geocentric)");
  cmd->add_option("--coefficients", args->coefficients, "IGRF coefficient table in the IAGA format (default IGRF-14)");
  cmd->callback([args] { run_field(*args); });
}

}  // namespace

MAGREC_COMMAND(20, setup_field);

}  // namespace magrec::cli
