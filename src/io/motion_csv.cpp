// Reconstructed motion along a session (at the measurements and on a uniform grid), its CSV form
// and its AEM export.
#include "magrec/io/motion_csv.hpp"

#include <cmath>
#include <iterator>
#include <limits>
#include <utility>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/frames/orbit_frame.hpp"
#include "magrec/frames/teme_gcrf.hpp"

namespace magrec {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The attitude-only part of a record at t1 + t_s: quaternions in the three frames, ω, Euler
// angles relative to Z, and δ.
MotionRecord attitude_record(const SessionEnvironment& environment, double t_s, const RotationalState& state,
                             const Eigen::Vector3d& p_seed) {
  MotionRecord m;
  const EnvironmentSample e = environment.evaluate_direct(t_s);
  m.time = environment.t1().plus_seconds(t_s);
  m.q_body_to_teme = state.q_body_to_teme;
  m.omega_body_rad_s = state.omega_body_rad_s;
  const Eigen::Matrix3d body_to_teme = quaternion_to_matrix(m.q_body_to_teme);
  const Eigen::Matrix3d z_to_teme = orbit_frame_to_teme(e.r_teme_km, e.v_teme_km_s);
  m.euler313_rad = euler313_from_matrix(z_to_teme.transpose() * body_to_teme);
  // The integrated Q is unit to ~1e-12 only; the derived quaternions are made from its unit form.
  const Eigen::Matrix3d unit_body_to_teme = quaternion_to_matrix(m.q_body_to_teme.normalized());
  m.q_body_to_gcrf = matrix_to_quaternion(teme_to_gcrf(m.time, environment.dut1_s()) * unit_body_to_teme);
  m.q_body_to_lvlh = matrix_to_quaternion(lvlh_to_inertial(e.r_teme_km, e.v_teme_km_s).transpose() * unit_body_to_teme);
  Eigen::Vector3d r_teme_km, h_teme_nT;
  environment.evaluate(t_s, r_teme_km, h_teme_nT);
  const Eigen::Vector3d h_body = body_to_teme.transpose() * h_teme_nT;
  const double norms = h_body.norm() * p_seed.norm();
  m.delta_rad = norms > 0 ? std::atan2(h_body.cross(p_seed).norm(), h_body.dot(p_seed)) : kNaN;
  m.h_model_device_nT = Eigen::Vector3d::Constant(kNaN);
  m.residual_nT = Eigen::Vector3d::Constant(kNaN);
  return m;
}

}  // namespace

std::vector<MotionRecord> reconstruct_motion(const SessionEnvironment& environment, const MeasurementModel& model,
                                             const std::vector<RotationalState>& states, const FitResult& result) {
  const std::vector<double>& t = model.times_s();
  if (states.size() != t.size())
    throw InputError(fmt::format("reconstruct_motion: {} states for {} measurement times", states.size(), t.size()));
  std::vector<MotionRecord> out;
  out.reserve(t.size());
  for (std::size_t n = 0; n < t.size(); ++n) {
    MotionRecord m = attitude_record(environment, t[n], states[n], result.parameters.p_seed);
    const auto col = static_cast<Eigen::Index>(n);
    m.h_model_device_nT = result.h_model_nT.col(col) + result.bias_nT;
    m.residual_nT = result.residual_nT.col(col);
    out.push_back(m);
  }
  return out;
}

std::vector<MotionRecord> reconstruct_motion_on_grid(std::shared_ptr<const SessionEnvironment> environment,
                                                     const FitResult& result, double step_s, double end_s,
                                                     const IntegratorOptions& options) {
  const InputLocation where{"--step", 0, "step"};
  if (!(step_s > 0) || !std::isfinite(step_s))
    throw InputError(where, fmt::format("the grid step {} s is not positive", step_s));
  if (!(end_s >= 0) || !std::isfinite(end_s))
    throw InputError(where, fmt::format("the grid end {} s is not valid", end_s));
  const double count = std::floor(end_s / step_s * (1.0 + 1e-12)) + 1.0;  // k step ≤ end, k = 0 included
  if (count > 1e7)
    throw InputError(
        where, fmt::format("a step of {} s over {:.0f} s gives {:.3g} points (more than 10^7)", step_s, end_s, count));
  std::vector<double> grid_s;
  grid_s.reserve(static_cast<std::size_t>(count));
  for (std::size_t k = 0; k < static_cast<std::size_t>(count); ++k)
    grid_s.push_back(std::min(static_cast<double>(k) * step_s, end_s));
  if (grid_s.size() > 1 && grid_s.back() <= grid_s[grid_s.size() - 2]) grid_s.pop_back();
  return reconstruct_motion_at(std::move(environment), result, grid_s, options, where);
}

std::vector<MotionRecord> reconstruct_motion_at(std::shared_ptr<const SessionEnvironment> environment,
                                                const FitResult& result, const std::vector<double>& times_s,
                                                const IntegratorOptions& options, const InputLocation& where) {
  // The environment is interpolated on [0, span] (plus a margin kept for the integrator's steps).
  const double span_s = environment->span_s();
  for (std::size_t k = 0; k < times_s.size(); ++k) {
    if (!std::isfinite(times_s[k]) || times_s[k] < 0.0 || times_s[k] > span_s)
      throw InputError(where, fmt::format("time {} s after t1 is outside the session [0, {} s]", times_s[k], span_s));
    if (k > 0 && !(times_s[k] > times_s[k - 1]))
      throw InputError(where, fmt::format("times must increase ({} s follows {} s)", times_s[k], times_s[k - 1]));
  }
  if (times_s.empty()) return {};
  const MeasurementModel at_model(environment, times_s, options);
  const std::vector<RotationalState> states = at_model.propagate(result.initial_state, result.parameters);
  std::vector<MotionRecord> out;
  out.reserve(times_s.size());
  for (std::size_t k = 0; k < times_s.size(); ++k)
    out.push_back(attitude_record(*environment, times_s[k], states[k], result.parameters.p_seed));
  return out;
}

namespace {

std::string motion_csv_header(bool measurement_columns) {
  std::string out = "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,";
  if (measurement_columns) out += "h1_model,h2_model,h3_model,res1,res2,res3,";
  out += "q_gcrf0,q_gcrf1,q_gcrf2,q_gcrf3,q_lvlh0,q_lvlh1,q_lvlh2,q_lvlh3\n";
  return out;
}

void append_motion_csv_row(std::string& out, const MotionRecord& m, bool measurement_columns) {
  const Eigen::Vector3d w = m.omega_body_rad_s * kDegPerRad, e = m.euler313_rad * kDegPerRad;
  fmt::format_to(std::back_inserter(out),
                 "{},{:.12f},{:.12f},{:.12f},{:.12f},{:.9f},{:.9f},{:.9f},{:.6f},{:.6f},{:.6f},", m.time.iso8601(3),
                 m.q_body_to_teme[0], m.q_body_to_teme[1], m.q_body_to_teme[2], m.q_body_to_teme[3], w[0], w[1], w[2],
                 e[0], e[1], e[2]);
  if (std::isfinite(m.delta_rad)) fmt::format_to(std::back_inserter(out), "{:.6f}", m.delta_rad * kDegPerRad);
  out += ',';
  if (measurement_columns)
    fmt::format_to(std::back_inserter(out), "{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},", m.h_model_device_nT[0],
                   m.h_model_device_nT[1], m.h_model_device_nT[2], m.residual_nT[0], m.residual_nT[1],
                   m.residual_nT[2]);
  const Quaternion4 &g = m.q_body_to_gcrf, &l = m.q_body_to_lvlh;
  fmt::format_to(std::back_inserter(out), "{:.12f},{:.12f},{:.12f},{:.12f},{:.12f},{:.12f},{:.12f},{:.12f}\n", g[0],
                 g[1], g[2], g[3], l[0], l[1], l[2], l[3]);
}

}  // namespace

std::string format_motion_csv(const std::vector<MotionRecord>& records, bool measurement_columns) {
  std::string out = motion_csv_header(measurement_columns);
  for (const MotionRecord& m : records) append_motion_csv_row(out, m, measurement_columns);
  return out;
}

void write_motion_csv(const std::string& path, const std::vector<MotionRecord>& records, bool measurement_columns) {
  constexpr std::size_t kChunkBytes = 1 << 20;
  AtomicFileWriter file(path);
  std::string chunk = motion_csv_header(measurement_columns);
  for (const MotionRecord& m : records) {
    append_motion_csv_row(chunk, m, measurement_columns);
    if (chunk.size() >= kChunkBytes) {
      file.write(chunk);
      chunk.clear();
    }
  }
  file.write(chunk);
  file.commit();
}

AemExport aem_export(const std::vector<MotionRecord>& records, AemReferenceFrame frame, const Tle& tle) {
  AemExport aem;
  aem.object_name = tle.name.empty() ? tle.catalog_number : tle.name;
  aem.object_id = aem_object_id_from_tle(tle.international_designator);
  aem.reference_frame = frame;
  for (const MotionRecord& r : records) {
    aem.time.push_back(r.time);
    aem.q_body_to_ref.push_back(frame == AemReferenceFrame::kGcrf ? r.q_body_to_gcrf : r.q_body_to_teme);
    aem.omega_body_rad_s.push_back(r.omega_body_rad_s);
  }
  return aem;
}

}  // namespace magrec
