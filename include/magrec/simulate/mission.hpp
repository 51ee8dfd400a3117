// Simulated missions: K sessions of one satellite over days or weeks, for the joint fit's tests,
// benchmarks and the bundled example (examples/mission/). The satellite's constants are the same in
// every session — λ, μ, γ, α, β, the noise σ and (by default) the dipole p — while each session has
// its own start time, initial rate and attitude, bias and sampling, and its own element set with an
// epoch shortly before the session, as an operator would fetch one per pass.
//
// A mission case is a CASE.toml (session_case.hpp; its [session] and [truth] describe the first
// session and the constants) with an optional [mission] table (keys and defaults in MissionSpec,
// docs/cli.md). Session k (0-based) starts at session.t1 + k · interval_days (± jitter), is sampled
// like the case with seed session.seed + k, has |ω| = |ω_truth| (1 + omega_scatter · g) about the
// truth's body-frame direction or a random one, a uniformly random attitude (or the truth's), bias
// bias_nT + bias_scatter_nT · g per component and p = p_truth (1 + dipole_scatter · g) per
// component, g standard normal draws from the mission's seed. Its TLE is the case's element set
// moved to an epoch tle_age_h before the session by the secular J2 rates of node, perigee and mean
// anomaly (synthetic elements, consistent with themselves; SGP4 then propagates from that epoch).
//
// Units: times UTC, durations as the key says (days, h, s), ω rad/s (body), p seed units, nT.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/session_case.hpp"
#include "magrec/simulate/simulate_session.hpp"

namespace magrec {

struct MissionSpec {
  int sessions = 5;                     // K
  double interval_days = 3.0;           // between the starts of consecutive sessions
  double jitter_h = 0.0;                // each start moved by a uniform draw in ±jitter_h
  double omega_scatter = 0.0;           // relative scatter of |ω| between sessions
  bool random_omega_direction = false;  // false: the truth's body-frame direction in every session
  bool random_attitude = true;          // false: the truth's attitude at every t1
  double bias_scatter_nT = 0.0;         // scatter of each bias component between sessions
  double dipole_scatter = 0.0;          // relative scatter of each dipole component (0: the same p)
  double tle_age_h = 6.0;               // each session's TLE epoch this long before its t1
  unsigned long long seed = 1;          // the draws between sessions
};

struct MissionCase {
  SessionCase base;
  MissionSpec mission;
};

// One planned session: its id ("s01", "s02", ...), its complete case (tle_text: its own element
// set) and that element set parsed.
struct MissionSessionPlan {
  std::string id;
  SessionCase session_case;
  Tle tle;
};

// The sessions of a mission (num_sessions overrides mission.sessions). Deterministic for the seeds.
std::vector<MissionSessionPlan> plan_mission(const MissionCase& mission, std::optional<int> num_sessions = {});

// The case's element set moved to `epoch` (secular J2 rates; see above), as a parsed set whose
// lines carry valid checksums. Throws InputError when the epoch cannot be written (before 1957 or
// after 2056).
Tle shift_tle_epoch(const Tle& tle, const UtcInstant& epoch);

// A planned session simulated: its environment and model (as `magrec simulate` builds them) and the
// readings with their truth.
struct SimulatedMissionSession {
  MissionSessionPlan plan;
  std::shared_ptr<const SessionEnvironment> environment;
  std::shared_ptr<const MeasurementModel> model;
  SimulatedSession data;
};

std::vector<SimulatedMissionSession> simulate_mission(const MissionCase& mission, std::optional<int> num_sessions = {});

}  // namespace magrec
