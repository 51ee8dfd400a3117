// The public SGP4 class: builds the model from a TLE, checks it at the epoch, and turns failed
// propagations into Sgp4Error. Output in TEME, km and km/s.
#include "magrec/orbit/sgp4.hpp"

#include <cmath>
#include <sstream>
#include <utility>

#include "orbit/sgp4_internal.hpp"

namespace magrec {
namespace {

[[noreturn]] void throw_sgp4_error(const Tle& tle, int code, double minutes, double offending) {
  std::ostringstream what;
  what << "SGP4 error " << code << " for satellite "
       << (tle.catalog_number.empty() ? std::to_string(tle.satnum) : tle.catalog_number);
  what.precision(6);
  what << std::fixed << " at " << minutes << " min from epoch: " << sgp4_detail::describe_error(code, offending);
  throw Sgp4Error(code, minutes, what.str());
}

void require_finite(const Tle& tle, double value, const char* field) {
  if (!std::isfinite(value)) {
    throw InputError(InputLocation{tle.source, tle.line_number, field}, std::string("SGP4 needs a finite ") + field);
  }
}

}  // namespace

Sgp4::Sgp4(const Tle& tle, GravityModel gravity, OpsMode mode) : tle_(tle), gravity_(gravity), mode_(mode) {
  require_finite(tle, tle.mean_motion_rev_per_day, "mean motion");
  require_finite(tle, tle.eccentricity, "eccentricity");
  require_finite(tle, tle.inclination_deg, "inclination");
  require_finite(tle, tle.raan_deg, "right ascension of the ascending node");
  require_finite(tle, tle.arg_perigee_deg, "argument of perigee");
  require_finite(tle, tle.mean_anomaly_deg, "mean anomaly");
  require_finite(tle, tle.bstar_per_earth_radius, "B* drag term");
  if (!(tle.mean_motion_rev_per_day > 0.0)) {
    throw_sgp4_error(tle, kSgp4NegativeMeanMotion, 0.0, tle.mean_motion_rev_per_day);
  }
  auto model = std::make_shared<sgp4_detail::Model>(sgp4_detail::initialize_model(tle, gravity, mode));
  // The reference initialisation ends with a propagation to the epoch; an element set that fails
  // there cannot be used at all.
  const sgp4_detail::Outcome at_epoch = sgp4_detail::propagate_model(*model, 0.0);
  if (at_epoch.error != 0) throw_sgp4_error(tle, at_epoch.error, 0.0, at_epoch.offending);
  model_ = std::move(model);
}

TemeState Sgp4::propagate_minutes(double minutes_since_epoch) const {
  if (!(std::fabs(minutes_since_epoch) <= kMaxMinutesFromEpoch)) {  // also catches NaN
    std::ostringstream what;
    what << "SGP4: time since epoch " << minutes_since_epoch << " min is not finite or beyond " << kMaxMinutesFromEpoch
         << " min";
    throw InputError(what.str());
  }
  const sgp4_detail::Outcome outcome = sgp4_detail::propagate_model(*model_, minutes_since_epoch);
  if (outcome.error != 0) throw_sgp4_error(tle_, outcome.error, minutes_since_epoch, outcome.offending);
  return outcome.state;
}

TemeState Sgp4::propagate(const UtcInstant& t) const { return propagate_minutes(t.seconds_since(tle_.epoch) / 60.0); }

bool Sgp4::deep_space() const noexcept { return model_->deep_space; }

}  // namespace magrec
