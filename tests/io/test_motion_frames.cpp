// motion.csv's frame columns and the uniform-grid motion of `magrec fit --step`
// (io/motion_csv.hpp), against independent constructions: the GCRF quaternion as the Hamilton
// product q(R_teme→gcrf) ∘ q_teme, the LVLH quaternion from axes built here from r and v, the grid
// states (and those at irregular times) against the per-sample states at coinciding times and
// against integrations that stop exactly at each time (no dense output), and the AEM export in
// both frames.
#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/frames/rotations.hpp"
#include "magrec/frames/teme_gcrf.hpp"
#include "magrec/io/aem.hpp"
#include "magrec/io/motion_csv.hpp"
#include "magrec/orbit/tle.hpp"

using namespace magrec;

namespace {

struct Session {
  Tle tle;
  std::shared_ptr<const SessionEnvironment> environment;
  std::vector<double> times_s;
  std::unique_ptr<MeasurementModel> model;
  FitResult result;
};

// 10 min at 1 s of a tumbling (|ω| ≈ 6 deg/s) Aist-like satellite with a dipole.
Session make_session() {
  Session s;
  s.tle = read_tle_file(std::string(MAGREC_TEST_DATA_DIR) + "/environment/aist-synthetic.tle").front();
  for (int k = 0; k <= 600; ++k) s.times_s.push_back(k);
  s.environment = std::make_shared<SessionEnvironment>(Sgp4(s.tle), IgrfModel::igrf14(),
                                                       UtcInstant::parse("2013-05-16T20:25:29Z"), 600.0);
  s.model = std::make_unique<MeasurementModel>(s.environment, s.times_s);
  s.result.initial_state.omega_body_rad_s = Eigen::Vector3d(0.05, -0.07, 0.06);
  s.result.initial_state.q_body_to_teme = Quaternion4(0.5, -0.3, 0.7, 0.2).normalized();
  s.result.parameters.lambda = 1.226;
  s.result.parameters.mu = 0.306;
  s.result.parameters.p_seed = Eigen::Vector3d(5e-5, -3e-5, 4e-5);
  s.result.h_model_nT = Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(s.times_s.size()));
  s.result.residual_nT = s.result.h_model_nT;
  return s;
}

// q and -q are one rotation: compare with the sign that matches.
void expect_same_rotation(const Quaternion4& a, const Quaternion4& b, double tol, const std::string& what) {
  const double sign = a.dot(b) < 0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a[i], sign * b[i], tol) << what << " component " << i;
}

}  // namespace

TEST(MotionFrames, GcrfAndLvlhQuaternionsAreTheCompositions) {
  const Session s = make_session();
  const std::vector<MotionRecord> motion = reconstruct_motion(
      *s.environment, *s.model, s.model->propagate(s.result.initial_state, s.result.parameters), s.result);
  ASSERT_EQ(motion.size(), s.times_s.size());
  for (std::size_t n = 0; n < motion.size(); n += 37) {
    const MotionRecord& m = motion[n];
    const Quaternion4 q_teme = m.q_body_to_teme.normalized();  // the integrated Q is unit to ~1e-12
    // GCRF: q_gcrf = q(R) ∘ q_teme (R maps TEME to GCRF components).
    const Quaternion4 q_r = matrix_to_quaternion(teme_to_gcrf(m.time, s.environment->dut1_s()));
    expect_same_rotation(m.q_body_to_gcrf, quaternion_multiply(q_r, q_teme), 1e-12, "gcrf " + std::to_string(n));
    // LVLH axes written out here: z = −r̂, y = −ĥ, x = y × z; the rotation LVLH -> TEME has them as
    // columns, and q_lvlh = q(M)⁻¹ ∘ q_teme.
    const EnvironmentSample e = s.environment->evaluate_direct(s.times_s[n]);
    const Eigen::Vector3d z = -e.r_teme_km / e.r_teme_km.norm();
    const Eigen::Vector3d h = e.r_teme_km.cross(e.v_teme_km_s);
    const Eigen::Vector3d y = -h / h.norm();
    Eigen::Matrix3d lvlh_to_teme;
    lvlh_to_teme << y.cross(z), y, z;
    const Quaternion4 q_l = quaternion_multiply(quaternion_conjugate(matrix_to_quaternion(lvlh_to_teme)), q_teme);
    expect_same_rotation(m.q_body_to_lvlh, q_l, 1e-12, "lvlh " + std::to_string(n));
    // The body's x axis in LVLH, directly: (body x in TEME) projected on the LVLH axes.
    const Eigen::Vector3d x_body_teme = quaternion_to_matrix(q_teme).col(0);
    const Eigen::Vector3d x_body_lvlh = quaternion_to_matrix(m.q_body_to_lvlh).col(0);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(x_body_lvlh[i], lvlh_to_teme.col(i).dot(x_body_teme), 1e-12);
  }
  // The CSV carries the new columns after res3.
  const std::string csv = format_motion_csv(motion);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,res1,res2,res3,"
            "q_gcrf0,q_gcrf1,q_gcrf2,q_gcrf3,q_lvlh0,q_lvlh1,q_lvlh2,q_lvlh3");
}

TEST(MotionFrames, GridEqualsSamplesAtCoincidingTimesAndDirectIntegrationBetween) {
  const Session s = make_session();
  const std::vector<MotionRecord> motion = reconstruct_motion(
      *s.environment, *s.model, s.model->propagate(s.result.initial_state, s.result.parameters), s.result);
  const double step_s = 2.5;
  const std::vector<MotionRecord> grid =
      reconstruct_motion_on_grid(s.environment, s.result, step_s, s.times_s.back(), IntegratorOptions{});
  ASSERT_EQ(grid.size(), 241u);  // 0, 2.5, ..., 600
  double worst_coincident = 0.0, worst_between = 0.0;
  for (std::size_t k = 0; k < grid.size(); ++k) {
    const double t = static_cast<double>(k) * step_s;
    EXPECT_NEAR(grid[k].time.seconds_since(s.environment->t1()), t, 1e-9);
    EXPECT_TRUE(std::isnan(grid[k].h_model_device_nT[0]));
    if (k % 2 == 0) {  // whole seconds: a measurement time
      const MotionRecord& m = motion[static_cast<std::size_t>(t)];
      for (int i = 0; i < 4; ++i) {
        EXPECT_NEAR(grid[k].q_body_to_teme[i], m.q_body_to_teme[i], 1e-9) << k;
        EXPECT_NEAR(grid[k].q_body_to_gcrf[i], m.q_body_to_gcrf[i], 1e-9) << k;
        EXPECT_NEAR(grid[k].q_body_to_lvlh[i], m.q_body_to_lvlh[i], 1e-9) << k;
        worst_coincident = std::max(worst_coincident, std::abs(grid[k].q_body_to_teme[i] - m.q_body_to_teme[i]));
      }
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(grid[k].omega_body_rad_s[i], m.omega_body_rad_s[i], 1e-12) << k;
    }
  }
  // Between samples: an integration that ends exactly at the grid time (its last step lands there,
  // no interpolation) at a few half-second points spread over the session.
  for (std::size_t k : {1u, 47u, 121u, 239u}) {
    const double t = static_cast<double>(k) * step_s;
    const MeasurementModel direct(s.environment, {t});
    const RotationalState state = direct.propagate(s.result.initial_state, s.result.parameters).front();
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(grid[k].q_body_to_teme[i], state.q_body_to_teme[i], 1e-9) << k;
      worst_between = std::max(worst_between, std::abs(grid[k].q_body_to_teme[i] - state.q_body_to_teme[i]));
    }
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(grid[k].omega_body_rad_s[i], state.omega_body_rad_s[i], 1e-11) << k;
  }
  std::printf("grid vs samples: max |dq| %.2g; grid vs direct integration: max |dq| %.2g\n", worst_coincident,
              worst_between);
  const std::string csv = format_motion_csv(grid, false);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,q_gcrf0,q_gcrf1,q_gcrf2,q_gcrf3,q_lvlh0,q_lvlh1,"
            "q_lvlh2,q_lvlh3");
  EXPECT_THROW(reconstruct_motion_on_grid(s.environment, s.result, 0.0, 600.0, IntegratorOptions{}), InputError);
  EXPECT_THROW(reconstruct_motion_on_grid(s.environment, s.result, 1e-5, 600.0, IntegratorOptions{}), InputError);
}

// Irregular times (the Python module's attitude_at): at a sample time the state of the fit, between
// samples the state of an integration that ends exactly there; times outside [0, span] or not
// increasing are refused with the caller's field name.
TEST(MotionFrames, MotionAtIrregularTimesEqualsSamplesAndDirectIntegration) {
  const Session s = make_session();
  const std::vector<MotionRecord> motion = reconstruct_motion(
      *s.environment, *s.model, s.model->propagate(s.result.initial_state, s.result.parameters), s.result);
  const std::vector<double> times_s = {0.0, 3.0, 17.25, 212.0, 401.7, 600.0};
  const std::vector<MotionRecord> at =
      reconstruct_motion_at(s.environment, s.result, times_s, IntegratorOptions{}, InputLocation{"", 0, "times"});
  ASSERT_EQ(at.size(), times_s.size());
  for (std::size_t k = 0; k < times_s.size(); ++k) {
    EXPECT_TRUE(std::isnan(at[k].residual_nT[0]));
    if (times_s[k] == std::floor(times_s[k])) {
      const MotionRecord& m = motion[static_cast<std::size_t>(times_s[k])];
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(at[k].q_body_to_teme[i], m.q_body_to_teme[i], 1e-9) << k;
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(at[k].euler313_rad[i], m.euler313_rad[i], 1e-9) << k;
    } else {
      const MeasurementModel direct(s.environment, {times_s[k]});
      const RotationalState state = direct.propagate(s.result.initial_state, s.result.parameters).front();
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(at[k].q_body_to_teme[i], state.q_body_to_teme[i], 1e-9) << k;
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(at[k].omega_body_rad_s[i], state.omega_body_rad_s[i], 1e-11) << k;
    }
  }
  const InputLocation where{"", 0, "times"};
  for (const std::vector<double>& bad : {std::vector<double>{-1.0}, std::vector<double>{600.5},
                                         std::vector<double>{5.0, 5.0}, std::vector<double>{std::nan("")}}) {
    try {
      (void)reconstruct_motion_at(s.environment, s.result, bad, IntegratorOptions{}, where);
      ADD_FAILURE() << "accepted " << bad.back();
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().field, "times");
    }
  }
  EXPECT_TRUE(reconstruct_motion_at(s.environment, s.result, {}, IntegratorOptions{}, where).empty());
}

TEST(MotionFrames, AemExportInGcrfCarriesTheGcrfQuaternion) {
  const Session s = make_session();
  const std::vector<MotionRecord> motion = reconstruct_motion(
      *s.environment, *s.model, s.model->propagate(s.result.initial_state, s.result.parameters), s.result);
  const std::vector<MotionRecord> few(motion.begin(), motion.begin() + 5);
  for (const AemReferenceFrame frame : {AemReferenceFrame::kTeme, AemReferenceFrame::kGcrf}) {
    const AemMessage message = parse_aem(format_aem(aem_export(few, frame, s.tle)));
    ASSERT_EQ(message.segments.size(), 1u);
    const AemBodyAttitude attitude = body_attitude(message.segments.front());
    EXPECT_EQ(attitude.reference_frame, frame == AemReferenceFrame::kGcrf ? "GCRF" : "TEMEOFDATE");
    for (std::size_t k = 0; k < few.size(); ++k)
      expect_same_rotation(
          attitude.q_body_to_ref[k],
          (frame == AemReferenceFrame::kGcrf ? few[k].q_body_to_gcrf : few[k].q_body_to_teme).normalized(), 1e-14,
          "aem " + std::to_string(k));
  }
  EXPECT_EQ(aem_reference_frame_from_name("gcrf"), AemReferenceFrame::kGcrf);
  EXPECT_EQ(aem_reference_frame_from_name("TEME"), AemReferenceFrame::kTeme);
  EXPECT_THROW(aem_reference_frame_from_name("ITRF"), InputError);
}
