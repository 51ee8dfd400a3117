// Simulated missions: the [mission] table of a CASE.toml, the plan of K sessions of one satellite
// (times, rates, attitudes, biases, element sets moved by the secular J2 rates) and their
// simulation. See mission.hpp. Units: UTC, days / h / s as named, rad/s (body), nT, seed units.
#include "magrec/simulate/mission.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include <fmt/format.h>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/orbit/sgp4.hpp"

namespace magrec {

namespace mission_internal {

// WGS-72, the constants of SGP4's default mode: μ [km³/s²], equatorial radius [km], J2.
constexpr double kMu_km3_s2 = 398600.8;
constexpr double kEarthRadius_km = 6378.135;
constexpr double kJ2 = 0.001082616;

double wrap_degrees(double angle_deg) {
  double a = std::fmod(angle_deg, 360.0);
  if (a < 0.0) a += 360.0;
  // A value that rounds to 360.0000 at 4 decimals is written as 0.
  return a >= 359.99995 ? 0.0 : a;
}

// Replaces columns [first, last] (1-based) of a TLE line and recomputes its checksum (column 69).
std::string with_columns(std::string line, int first, const std::string& text) {
  line.replace(static_cast<std::size_t>(first - 1), text.size(), text);
  line.resize(68);
  return line + std::to_string(tle_checksum(line));
}

}  // namespace mission_internal

Tle shift_tle_epoch(const Tle& tle, const UtcInstant& epoch) {
  using namespace mission_internal;
  const CalendarTime cal = epoch.calendar();
  if (cal.year < 1957 || cal.year > 2056)
    throw InputError(InputLocation{"", 0, "epoch"}, fmt::format("a TLE cannot carry the epoch {}", epoch.iso8601(3)));
  const UtcInstant year_start = UtcInstant::from_calendar(cal.year, 1, 1, 0, 0, 0.0);
  const double day = 1.0 + epoch.seconds_since(year_start) / 86400.0;
  std::string day_text = fmt::format("{:012.8f}", day);
  if (day_text.size() != 12) throw InputError(InputLocation{"", 0, "epoch"}, "day of year out of range");
  const std::string epoch_text = fmt::format("{:02d}", cal.year % 100) + day_text;

  // Secular J2 rates of node, perigee and mean anomaly (Vallado, Fundamentals of Astrodynamics, §9.6).
  const double n_rad_s = tle.mean_motion_rev_per_day * 2.0 * std::numbers::pi / 86400.0;
  const double a_km = std::cbrt(kMu_km3_s2 / (n_rad_s * n_rad_s));
  const double e = tle.eccentricity;
  const double p_km = a_km * (1.0 - e * e);
  const double ci = std::cos(tle.inclination_deg * kRadPerDeg);
  const double k = 1.5 * kJ2 * (kEarthRadius_km / p_km) * (kEarthRadius_km / p_km) * n_rad_s;
  const double raan_rate = -k * ci;                                                                // rad/s
  const double perigee_rate = 0.5 * k * (5.0 * ci * ci - 1.0);                                     // rad/s
  const double anomaly_rate = n_rad_s + 0.5 * k * std::sqrt(1.0 - e * e) * (3.0 * ci * ci - 1.0);  // rad/s
  const double dt_s = epoch.seconds_since(tle.epoch);
  const double raan = wrap_degrees(tle.raan_deg + raan_rate * dt_s * kDegPerRad);
  const double perigee = wrap_degrees(tle.arg_perigee_deg + perigee_rate * dt_s * kDegPerRad);
  const double anomaly = wrap_degrees(tle.mean_anomaly_deg + anomaly_rate * dt_s * kDegPerRad);
  const long revolutions =
      tle.revolution_number + static_cast<long>(std::floor(anomaly_rate * dt_s / (2.0 * std::numbers::pi)));
  const long rev = ((revolutions % 100000) + 100000) % 100000;

  std::string line1 = with_columns(tle.line1.substr(0, 69), 19, epoch_text);
  std::string line2 = tle.line2.substr(0, 69);
  line2.replace(17, 8, fmt::format("{:8.4f}", raan));
  line2.replace(34, 8, fmt::format("{:8.4f}", perigee));
  line2 = with_columns(line2, 44, fmt::format("{:8.4f}", anomaly));
  line2 = with_columns(line2, 64, fmt::format("{:5d}", rev));
  return parse_tle(line1, line2, "<shifted element set>", 1, tle.name);
}

std::vector<MissionSessionPlan> plan_mission(const MissionCase& mission, std::optional<int> num_sessions) {
  const MissionSpec& m = mission.mission;
  const SessionCase& base = mission.base;
  const int count = num_sessions.value_or(m.sessions);
  if (count < 1 || count > 1000) throw InputError(InputLocation{"", 0, "sessions"}, "must be in 1 .. 1000");
  const std::vector<Tle> sets = parse_tle_text(base.tle_text, base.tle_source);
  const Tle& reference = nearest_tle(sets, base.t1);
  const int width = std::max(2, static_cast<int>(std::to_string(count).size()));

  // One stream for the whole mission, each session drawing the same number of values in the same
  // order, so session k does not depend on how many sessions follow it.
  std::mt19937_64 rng(m.seed ^ 0xD1B54A32D192ED03ULL);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const double rate = base.initial.omega_body_rad_s.norm();
  const Eigen::Vector3d direction =
      rate > 0.0 ? Eigen::Vector3d(base.initial.omega_body_rad_s / rate) : Eigen::Vector3d::UnitZ();
  std::vector<MissionSessionPlan> plans;
  for (int k = 0; k < count; ++k) {
    const double jitter_s = uniform(rng) * m.jitter_h * 3600.0;
    const double rate_factor = 1.0 + m.omega_scatter * gauss(rng);
    Eigen::Vector3d random_direction;
    for (int i = 0; i < 3; ++i) random_direction[i] = gauss(rng);
    Eigen::Vector4d random_q;
    for (int i = 0; i < 4; ++i) random_q[i] = gauss(rng);
    Eigen::Vector3d bias_offset, dipole_factor;
    for (int i = 0; i < 3; ++i) bias_offset[i] = m.bias_scatter_nT * gauss(rng);
    for (int i = 0; i < 3; ++i) dipole_factor[i] = 1.0 + m.dipole_scatter * gauss(rng);

    MissionSessionPlan plan;
    plan.id = fmt::format("s{:0{}d}", k + 1, width);
    // Session 1 is the case itself; the others draw their own state, bias and dipole.
    SessionCase c = base;
    c.seed = base.seed + static_cast<unsigned long long>(k);
    if (base.noise_seed) c.noise_seed = *base.noise_seed + static_cast<unsigned long long>(k);
    if (k > 0) {
      // Whole seconds after the first start, so the readings' times stay exact in a CSV (ms).
      c.t1 = base.t1.plus_seconds(std::round(k * m.interval_days * 86400.0 + jitter_s));
      const Eigen::Vector3d axis =
          m.random_omega_direction ? Eigen::Vector3d(random_direction.normalized()) : direction;
      c.initial.omega_body_rad_s = rate * std::abs(rate_factor) * axis;
      if (m.random_attitude) c.initial.q_body_to_teme = random_q.normalized();
      c.bias_nT = base.bias_nT + bias_offset;
      c.truth.p_seed = base.truth.p_seed.cwiseProduct(dipole_factor);
    }
    plan.tle = shift_tle_epoch(reference, c.t1.plus_seconds(-m.tle_age_h * 3600.0));
    c.tle_text = (plan.tle.name.empty() ? "" : plan.tle.name + "\n") + plan.tle.line1 + "\n" + plan.tle.line2 + "\n";
    c.tle_source = plan.id + "/satellite.tle";
    plan.session_case = std::move(c);
    plans.push_back(std::move(plan));
  }
  return plans;
}

std::vector<SimulatedMissionSession> simulate_mission(const MissionCase& mission, std::optional<int> num_sessions) {
  std::vector<SimulatedMissionSession> out;
  for (MissionSessionPlan& plan : plan_mission(mission, num_sessions)) {
    SimulatedMissionSession s;
    const SessionCase& c = plan.session_case;
    const std::vector<double> times = session_sample_times(c);
    // As `magrec simulate` builds them (apps/magrec/cmd_simulate.cpp).
    s.environment =
        std::make_shared<SessionEnvironment>(Sgp4(plan.tle), IgrfModel::igrf14(), c.t1, std::max(times.back(), 1.0));
    s.model = std::make_shared<MeasurementModel>(s.environment, times);
    s.data = simulate_session(c, *s.model);
    s.plan = std::move(plan);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace magrec
