// Tests of the CCSDS AEM reader/writer (include/magrec/io/aem.hpp):
// - the published examples of CCSDS 504.0-B-2 annex G (figures G-4 and G-5, typed in as data in
//   tests/data/aem/, see SOURCES.md) read value by value;
// - the quaternion direction against the standard's own worked example (annex F2.2) and its
//   M_BA formula (annex F2.1) typed into this test;
// - hand-made version 1 files (QUATERNION_TYPE = FIRST, ATTITUDE_DIR = B2A with rates);
// - our v2.0 output checked by a small independent KVN reader written here (every mandatory
//   keyword of tables 4-2 and 4-3 present once, in order, with a valid value);
// - write-then-read round trip of every value to 1e-12, and malformed inputs giving file:line.
// Quaternions: magrec's Q scalar first, body to TEME; AEM (Q1, Q2, Q3, QC) from A to B.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/angles.hpp"
#include "common/random_vector.hpp"
#include "magrec/core/error.hpp"
#include "magrec/frames/rotations.hpp"
#include "magrec/io/aem.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

const std::string kData = std::string(MAGREC_TEST_DATA_DIR) + "/aem/";
using magrec::test::kPi;

fs::path fresh_directory() {
  std::string pattern = (fs::temp_directory_path() / "magrec_aem_XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  return fs::path(pattern);
}

UtcInstant utc(int y, int mo, int d, int h, int mi, double s) { return UtcInstant::from_calendar(y, mo, d, h, mi, s); }

// ---------------------------------------------------------------- published examples (annex G)

TEST(AemPublishedExample, FigureG4TwoQuaternionSegments) {
  const AemMessage m = read_aem(kData + "ccsds_504_0_b_2_figure_g4.aem");
  EXPECT_EQ(m.header.version, "2.0");
  EXPECT_EQ(m.header.creation_date, "2002-11-04T17:22:31");
  EXPECT_EQ(m.header.originator, "NASA/JPL");
  EXPECT_EQ(m.header.message_id, "A701523");
  EXPECT_TRUE(m.warnings.empty()) << m.warnings.front();
  ASSERT_EQ(m.segments.size(), 2u);

  const AemMetadata& a = m.segments[0].metadata;
  ASSERT_EQ(a.comments.size(), 3u);
  EXPECT_EQ(a.comments[0], "This file was produced by M.R. Somebody, MSOO NAV/JPL.");
  EXPECT_EQ(a.object_name, "MARS_GLOBAL_SURVEYOR");
  EXPECT_EQ(a.object_id, "1996-062A");
  EXPECT_EQ(a.center_name, "MARS BARYCENTER");
  EXPECT_EQ(a.ref_frame_a, "EME2000");
  EXPECT_EQ(a.ref_frame_b, "SC_BODY_1");
  EXPECT_EQ(a.time_system, "UTC");
  EXPECT_EQ(a.attitude_type, "QUATERNION");
  EXPECT_EQ(a.interpolation_method, "HERMITE");
  ASSERT_TRUE(a.interpolation_degree.has_value());
  EXPECT_EQ(*a.interpolation_degree, 7);
  EXPECT_EQ(a.start, utc(1996, 11, 28, 21, 29, 7.2555));
  EXPECT_EQ(a.stop, utc(1996, 11, 30, 1, 28, 2.5555));
  EXPECT_EQ(a.useable_start_time, "1996-11-28T22:08:02.5555");

  // Every number of the figure, as printed.
  const double q1[4][4] = {{0.56748, 0.03146, 0.45689, 0.68427},
                           {0.42319, -0.45697, 0.23784, 0.74533},
                           {-0.84532, 0.26974, -0.06532, 0.45652},
                           {0.74563, -0.45375, 0.36875, 0.31964}};
  const double q2[4][4] = {{-0.64585, 0.018542, -0.23854, 0.72501},
                           {0.87451, -0.43475, 0.13458, 0.16767},
                           {0.03125, -0.65874, 0.23458, 0.71418},
                           {-0.25485, 0.58745, -0.36845, 0.67394}};
  const UtcInstant t1[4] = {utc(1996, 11, 28, 21, 29, 7.2555), utc(1996, 11, 28, 22, 8, 3.5555),
                            utc(1996, 11, 28, 22, 8, 4.5555), utc(1996, 11, 30, 1, 28, 2.5555)};
  const UtcInstant t2[4] = {utc(1996, 12, 18, 12, 5, 0.5555), utc(1996, 12, 18, 12, 10, 5.5555),
                            utc(1996, 12, 18, 12, 10, 10.5555), utc(1996, 12, 28, 21, 28, 0.5555)};
  for (int s = 0; s < 2; ++s) {
    const AemSegment& seg = m.segments[static_cast<std::size_t>(s)];
    ASSERT_EQ(seg.records.size(), 4u);
    for (std::size_t k = 0; k < 4; ++k) {
      const AemRecord& r = seg.records[k];
      EXPECT_EQ(r.epoch, s == 0 ? t1[k] : t2[k]) << "segment " << s << " line " << k;
      ASSERT_EQ(r.values.size(), 4u);
      ASSERT_TRUE(r.q_a2b_scalar_last.has_value());
      EXPECT_FALSE(r.angvel_deg_s.has_value());
      for (int i = 0; i < 4; ++i) {
        const double expected = s == 0 ? q1[k][i] : q2[k][i];
        EXPECT_EQ(r.values[static_cast<std::size_t>(i)], expected);
        EXPECT_EQ((*r.q_a2b_scalar_last)[i], expected);  // v2: Q1 Q2 Q3 QC, A to B, as written
      }
    }
  }
  EXPECT_EQ(m.segments[1].metadata.object_name, "mars_global_surveyor");
  EXPECT_FALSE(m.segments[1].metadata.interpolation_degree.has_value());

  // Decoded into magrec's convention: scalar first, unit, body -> EME2000 components.
  const AemBodyAttitude att = body_attitude(m.segments[0]);
  EXPECT_EQ(att.reference_frame, "EME2000");
  ASSERT_EQ(att.q_body_to_ref.size(), 4u);
  EXPECT_TRUE(att.omega_body_rad_s.empty());
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector4d q(q1[k][0], q1[k][1], q1[k][2], q1[k][3]);
    const double n = q.norm();
    EXPECT_NEAR(n, 1.0, 1e-4);  // the figure prints 5 digits
    EXPECT_NEAR(att.q_body_to_ref[k][0], q[3] / n, 1e-15);
    EXPECT_NEAR(att.q_body_to_ref[k][1], q[0] / n, 1e-15);
    EXPECT_NEAR(att.q_body_to_ref[k][2], q[1] / n, 1e-15);
    EXPECT_NEAR(att.q_body_to_ref[k][3], q[2] / n, 1e-15);
  }
}

TEST(AemPublishedExample, FigureG5SpinnerWithDayOfYearEpochs) {
  const AemMessage m = read_aem(kData + "ccsds_504_0_b_2_figure_g5.aem");
  ASSERT_EQ(m.segments.size(), 1u);
  const AemSegment& seg = m.segments[0];
  EXPECT_EQ(m.header.creation_date, "2008-071T17:09:49");
  EXPECT_EQ(seg.metadata.attitude_type, "SPIN");
  EXPECT_EQ(seg.metadata.ref_frame_a, "J2000");
  ASSERT_EQ(seg.data_comments.size(), 1u);
  EXPECT_EQ(seg.data_comments[0], "Spin KF ground solution, SPINKF rates");
  // 2006 day 090 is 31 March (31 + 28 + 31 = 90).
  EXPECT_EQ(seg.metadata.start, utc(2006, 3, 31, 5, 0, 0.071));
  ASSERT_EQ(seg.records.size(), 8u);
  EXPECT_EQ(seg.records[7].epoch, utc(2006, 3, 31, 5, 0, 0.946));
  EXPECT_EQ(seg.records[0].values, (std::vector<double>{268.62511, 68.448486, 159.69509, -109.96528}));
  EXPECT_EQ(seg.records[7].values, (std::vector<double>{268.43571, 68.332398, 63.662262, -109.96304}));
  EXPECT_FALSE(seg.records[0].q_a2b_scalar_last.has_value());
  EXPECT_THROW((void)body_attitude(seg), InputError);  // not a quaternion segment
}

// ---------------------------------------------------------------- direction convention (annex F2)

// Annex F2.1 of 504.0-B-2: the frame transformation matrix X_B = M_BA X_A of the quaternion
// (Q1, Q2, Q3, QC) from A to B, typed in from the standard.
Eigen::Matrix3d m_ba_annex_f2(double q1, double q2, double q3, double qc) {
  Eigen::Matrix3d m;
  m << q1 * q1 - q2 * q2 - q3 * q3 + qc * qc, 2 * (q1 * q2 + q3 * qc), 2 * (q1 * q3 - q2 * qc), 2 * (q1 * q2 - q3 * qc),
      -q1 * q1 + q2 * q2 - q3 * q3 + qc * qc, 2 * (q2 * q3 + q1 * qc), 2 * (q1 * q3 + q2 * qc), 2 * (q2 * q3 - q1 * qc),
      -q1 * q1 - q2 * q2 + q3 * q3 + qc * qc;
  return m;
}

TEST(AemConvention, AnnexF22WorkedExample) {
  // "Frame B obtained from frame A by a rotation of axis Z and angle +90 degrees ... the
  // quaternion from A to B is Q1 = 0, Q2 = 0, Q3 = 0.7071, QC = 0.7071; X_A = [1, 0, 0] has
  // coordinates X_B = [0, -1, 0]."
  const std::string text =
      "CCSDS_AEM_VERS = 2.0\nCREATION_DATE = 2024-01-01T00:00:00\nORIGINATOR = TEST\nMETA_START\n"
      "OBJECT_NAME = X\nOBJECT_ID = UNKNOWN\nREF_FRAME_A = EME2000\nREF_FRAME_B = SC_BODY_1\nTIME_SYSTEM = UTC\n"
      "START_TIME = 2024-01-01T00:00:00\nSTOP_TIME = 2024-01-01T00:00:00\nATTITUDE_TYPE = QUATERNION\nMETA_STOP\n"
      "DATA_START\n2024-01-01T00:00:00 0 0 0.70710678118654752 0.70710678118654752\nDATA_STOP\n";
  const AemBodyAttitude att = body_attitude(parse_aem(text).segments[0]);
  const Eigen::Matrix3d c = quaternion_to_matrix(att.q_body_to_ref[0]);  // body -> EME2000 components
  const Eigen::Vector3d x_b = c.transpose() * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(x_b[0], 0.0, 1e-15);
  EXPECT_NEAR(x_b[1], -1.0, 1e-15);
  EXPECT_NEAR(x_b[2], 0.0, 1e-15);
  // The X axis of B has coordinates (0, 1, 0) in A: first column of C.
  EXPECT_NEAR(c(0, 0), 0.0, 1e-15);
  EXPECT_NEAR(c(1, 0), 1.0, 1e-15);
  EXPECT_NEAR(c(2, 0), 0.0, 1e-15);
}

TEST(AemConvention, WrittenQuaternionObeysAnnexF21Formula) {
  // For arbitrary attitudes Q (body -> TEME), the quaternion we write must give, through the
  // standard's M_BA formula, the body components of any TEME vector: x_body = M_BA y_teme, where
  // y_teme = Q ∘ (0, x_body) ∘ Q⁻¹ is the definition of docs/design.md §2.2 (computed by quaternion products).
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  AemExport data;
  data.creation_date = utc(2024, 1, 1, 0, 0, 0);
  for (int k = 0; k < 20; ++k) {
    data.time.push_back(utc(2024, 1, 1, 0, 0, k));
    data.q_body_to_ref.push_back(magrec::test::random_vector<4>(g, rng).normalized());
    data.omega_body_rad_s.push_back(magrec::test::random_vector<3>(g, rng) * 0.01);
  }
  data.continuous_sign = false;
  const AemMessage m = parse_aem(format_aem(data));
  for (int k = 0; k < 20; ++k) {
    const auto& v = m.segments[0].records[static_cast<std::size_t>(k)].values;
    const Eigen::Matrix3d m_ba = m_ba_annex_f2(v[0], v[1], v[2], v[3]);
    const Quaternion4& q = data.q_body_to_ref[static_cast<std::size_t>(k)];
    const Eigen::Vector3d x_body = magrec::test::random_vector<3>(g, rng);
    const Quaternion4 y = quaternion_multiply(quaternion_multiply(q, Quaternion4(0, x_body[0], x_body[1], x_body[2])),
                                              quaternion_conjugate(q));
    const Eigen::Vector3d back = m_ba * y.tail<3>();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], x_body[i], 1e-13) << "k " << k << " i " << i;
    // ANGVEL in deg/s, body components.
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(v[static_cast<std::size_t>(4 + i)],
                  data.omega_body_rad_s[static_cast<std::size_t>(k)][i] * 180.0 / kPi, 1e-14);
  }
}

// ---------------------------------------------------------------- version 1 files

TEST(AemVersion1, ScalarFirstGivesTheSameAttitudesAsFigureG4) {
  const AemMessage v1 = read_aem(kData + "handmade_v1_first_a2b.aem");
  const AemMessage v2 = read_aem(kData + "ccsds_504_0_b_2_figure_g4.aem");
  EXPECT_EQ(v1.header.version, "1.0");
  ASSERT_EQ(v1.segments.size(), 1u);
  EXPECT_EQ(v1.segments[0].metadata.quaternion_type, "FIRST");
  EXPECT_EQ(v1.segments[0].metadata.attitude_dir, "A2B");
  ASSERT_EQ(v1.segments[0].records.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(v1.segments[0].records[k].epoch, v2.segments[0].records[k].epoch);
    for (int i = 0; i < 4; ++i)
      EXPECT_EQ((*v1.segments[0].records[k].q_a2b_scalar_last)[i], (*v2.segments[0].records[k].q_a2b_scalar_last)[i]);
  }
}

TEST(AemVersion1, B2AWithRatesInFrameA) {
  // Frame B = A turned by 90 deg + 6 deg/s * t about Z (see the file's comments).
  const AemMessage m = read_aem(kData + "handmade_v1_rate_b2a.aem");
  const AemSegment& seg = m.segments[0];
  EXPECT_EQ(seg.metadata.attitude_type, "QUATERNION/RATE");
  EXPECT_EQ(seg.metadata.angvel_frame, "REF_FRAME_A");
  const AemBodyAttitude att = body_attitude(seg);
  ASSERT_EQ(att.time.size(), 2u);
  EXPECT_EQ(att.time[1], utc(2010, 4, 10, 12, 0, 2.5));
  for (std::size_t k = 0; k < 2; ++k) {
    const double angle = (90.0 + 6.0 * 2.5 * static_cast<double>(k)) * kPi / 180.0;
    // B's axes in A: C = Rz(angle), so magrec's Q = (cos(angle/2), 0, 0, sin(angle/2)).
    EXPECT_NEAR(att.q_body_to_ref[k][0], std::cos(angle / 2), 1e-15);
    EXPECT_NEAR(att.q_body_to_ref[k][1], 0.0, 1e-15);
    EXPECT_NEAR(att.q_body_to_ref[k][2], 0.0, 1e-15);
    EXPECT_NEAR(att.q_body_to_ref[k][3], std::sin(angle / 2), 1e-15);
    // The body turns at +6 deg/s about its Z axis (= A's Z axis).
    EXPECT_NEAR(att.omega_body_rad_s[k][0], 0.0, 1e-15);
    EXPECT_NEAR(att.omega_body_rad_s[k][1], 0.0, 1e-15);
    EXPECT_NEAR(att.omega_body_rad_s[k][2], 6.0 * kPi / 180.0, 1e-15);
  }
}

TEST(AemVersion1, BodyAsFrameAAndRatesInFrameB) {
  // The same spinner written with the frames the other way round: A = SC_BODY_1, B = EME2000,
  // A2B, quaternion from body to inertial = conjugate; rate of EME2000 relative to the body,
  // in EME2000 components: -6 deg/s about Z.
  const std::string text =
      "CCSDS_AEM_VERS = 1.0\nCREATION_DATE = 2010-04-10T12:00:00\nORIGINATOR = TEST\nMETA_START\n"
      "OBJECT_NAME = X\nOBJECT_ID = UNKNOWN\nREF_FRAME_A = SC_BODY_1\nREF_FRAME_B = EME2000\nATTITUDE_DIR = A2B\n"
      "TIME_SYSTEM = UTC\nSTART_TIME = 2010-04-10T12:00:00\nSTOP_TIME = 2010-04-10T12:00:00\n"
      "ATTITUDE_TYPE = QUATERNION/RATE\nQUATERNION_TYPE = FIRST\nRATE_FRAME = REF_FRAME_B\nMETA_STOP\nDATA_START\n"
      "2010-04-10T12:00:00 0.70710678118654752 0 0 -0.70710678118654752 0 0 -6\nDATA_STOP\n";
  const AemBodyAttitude att = body_attitude(parse_aem(text, "inline.aem").segments[0]);
  EXPECT_EQ(att.reference_frame, "EME2000");
  EXPECT_NEAR(att.q_body_to_ref[0][0], std::cos(kPi / 4), 1e-15);
  EXPECT_NEAR(att.q_body_to_ref[0][3], std::sin(kPi / 4), 1e-15);
  EXPECT_NEAR(att.omega_body_rad_s[0][0], 0.0, 1e-15);
  EXPECT_NEAR(att.omega_body_rad_s[0][1], 0.0, 1e-15);
  EXPECT_NEAR(att.omega_body_rad_s[0][2], 6.0 * kPi / 180.0, 1e-15);
}

TEST(AemVersion2, RemovedV1KeywordsAreHonouredWithAWarning) {
  const std::string text =
      "CCSDS_AEM_VERS = 2.0\nCREATION_DATE = 2024-01-01T00:00:00\nORIGINATOR = TEST\nMETA_START\n"
      "OBJECT_NAME = X\nOBJECT_ID = UNKNOWN\nREF_FRAME_A = EME2000\nREF_FRAME_B = SC_BODY_1\nATTITUDE_DIR = A2B\n"
      "TIME_SYSTEM = UTC\nSTART_TIME = 2024-01-01T00:00:00\nSTOP_TIME = 2024-01-01T00:00:00\n"
      "ATTITUDE_TYPE = QUATERNION\nQUATERNION_TYPE = FIRST\nMETA_STOP\nDATA_START\n"
      "2024-01-01T00:00:00 0.5 0.5 0.5 0.5\nDATA_STOP\n";
  const AemMessage m = parse_aem(text);
  EXPECT_EQ(m.warnings.size(), 2u);
  EXPECT_EQ(m.segments[0].records[0].q_a2b_scalar_last->x(), 0.5);
}

// ---------------------------------------------------------------- our output, independently checked

// A small KVN reader independent of src/io/aem.cpp: returns the keyword lines of the header and
// of the (single) metadata block in order, and the data lines.
struct IndependentAem {
  std::vector<std::pair<std::string, std::string>> header, metadata;
  std::vector<std::vector<std::string>> data;
  std::vector<std::string> structure;  // META_START, META_STOP, DATA_START, DATA_STOP in order
};

IndependentAem independent_parse(const std::string& text) {
  IndependentAem out;
  std::istringstream in(text);
  std::string line;
  int section = 0;  // 0 header, 1 metadata, 2 between, 3 data, 4 after
  const std::regex kv(R"(^\s*([A-Z0-9_]+)\s*=\s*(.*?)\s*$)");
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (line.rfind("COMMENT", 0) == 0) continue;
    std::smatch match;
    if (line == "META_START" || line == "META_STOP" || line == "DATA_START" || line == "DATA_STOP") {
      out.structure.push_back(line);
      section += 1;
      continue;
    }
    if (section == 3) {
      std::istringstream words(line);
      std::vector<std::string> tokens;
      std::string w;
      while (words >> w) tokens.push_back(w);
      out.data.push_back(tokens);
    } else if (std::regex_match(line, match, kv)) {
      (section == 0 ? out.header : out.metadata).emplace_back(match[1], match[2]);
    } else {
      ADD_FAILURE() << "unexpected line: " << line;
    }
  }
  return out;
}

TEST(AemWriter, MandatoryKeywordsOfTables42And43PresentAndValid) {
  AemExport data;
  data.object_name = "AIST";
  data.object_id = aem_object_id_from_tle("13015D");
  data.creation_date = utc(2024, 5, 6, 7, 8, 9.5);
  data.comments = {"magrec test export"};
  for (int k = 0; k < 5; ++k) {
    data.time.push_back(utc(2013, 5, 16, 20, 25, 29.0).plus_seconds(10.0 * k));
    data.q_body_to_ref.push_back(quaternion_from_rotation_vector(Eigen::Vector3d(0.1, -0.2, 0.3) * k));
    data.omega_body_rad_s.push_back(Eigen::Vector3d(0.01, -0.02, 0.03));
  }
  const std::string text = format_aem(data);
  const IndependentAem aem = independent_parse(text);

  // First line and header (table 4-2): CCSDS_AEM_VERS (M) first, CREATION_DATE (M), ORIGINATOR (M).
  EXPECT_EQ(text.substr(0, text.find('\n')), "CCSDS_AEM_VERS = 2.0");
  const std::regex epoch(R"(^\d{4}-(\d{2}-\d{2}|\d{3})T\d{2}:\d{2}:\d{2}(\.\d+)?Z?$)");  // 6.8.9
  std::map<std::string, std::string> header(aem.header.begin(), aem.header.end());
  ASSERT_EQ(header.size(), aem.header.size()) << "a header keyword repeated";
  const std::set<std::string> header_allowed = {"CCSDS_AEM_VERS", "CLASSIFICATION", "CREATION_DATE", "ORIGINATOR",
                                                "MESSAGE_ID"};
  for (const auto& [k, v] : aem.header) EXPECT_TRUE(header_allowed.contains(k)) << k;
  EXPECT_EQ(aem.header.front().first, "CCSDS_AEM_VERS");
  EXPECT_EQ(header["CCSDS_AEM_VERS"], "2.0");
  EXPECT_TRUE(std::regex_match(header["CREATION_DATE"], epoch)) << header["CREATION_DATE"];
  EXPECT_EQ(header["CREATION_DATE"], "2024-05-06T07:08:09.500");
  EXPECT_FALSE(header["ORIGINATOR"].empty());

  // Structure (table 4-1): one segment, META_START .. META_STOP, DATA_START .. DATA_STOP.
  EXPECT_EQ(aem.structure, (std::vector<std::string>{"META_START", "META_STOP", "DATA_START", "DATA_STOP"}));

  // Metadata (table 4-3), in the table's order; mandatory ones present; only table keywords.
  const std::vector<std::string> table_order = {
      "OBJECT_NAME",   "OBJECT_ID",     "CENTER_NAME",        "REF_FRAME_A",          "REF_FRAME_B",
      "TIME_SYSTEM",   "START_TIME",    "USEABLE_START_TIME", "USEABLE_STOP_TIME",    "STOP_TIME",
      "ATTITUDE_TYPE", "EULER_ROT_SEQ", "ANGVEL_FRAME",       "INTERPOLATION_METHOD", "INTERPOLATION_DEGREE"};
  const std::vector<std::string> mandatory = {"OBJECT_NAME", "OBJECT_ID",  "REF_FRAME_A", "REF_FRAME_B",
                                              "TIME_SYSTEM", "START_TIME", "STOP_TIME",   "ATTITUDE_TYPE"};
  std::map<std::string, std::string> meta(aem.metadata.begin(), aem.metadata.end());
  ASSERT_EQ(meta.size(), aem.metadata.size()) << "a metadata keyword repeated";
  int previous = -1;
  for (const auto& [k, v] : aem.metadata) {
    const auto it = std::find(table_order.begin(), table_order.end(), k);
    ASSERT_NE(it, table_order.end()) << k << " is not a table 4-3 keyword (e.g. v1's QUATERNION_TYPE)";
    const int index = static_cast<int>(it - table_order.begin());
    EXPECT_GT(index, previous) << k << " out of the table's order";
    previous = index;
  }
  for (const auto& k : mandatory) EXPECT_TRUE(meta.contains(k)) << "mandatory " << k << " missing";
  EXPECT_EQ(meta["OBJECT_NAME"], "AIST");
  EXPECT_TRUE(std::regex_match(meta["OBJECT_ID"], std::regex(R"(^\d{4}-\d{3}[A-Z]{1,3}$)"))) << meta["OBJECT_ID"];
  EXPECT_EQ(meta["OBJECT_ID"], "2013-015D");
  EXPECT_EQ(meta["CENTER_NAME"], "EARTH");
  EXPECT_EQ(meta["REF_FRAME_A"], "TEMEOFDATE");  // SANA celestial-body reference frames
  EXPECT_TRUE(std::regex_match(meta["REF_FRAME_B"], std::regex(R"(^SC_BODY_\d+$)")));  // SANA spacecraft body frames
  EXPECT_EQ(meta["TIME_SYSTEM"], "UTC");
  EXPECT_EQ(meta["ATTITUDE_TYPE"], "QUATERNION/ANGVEL");
  EXPECT_EQ(meta["ANGVEL_FRAME"], meta["REF_FRAME_B"]);
  EXPECT_TRUE(std::regex_match(meta["START_TIME"], epoch));
  EXPECT_TRUE(std::regex_match(meta["STOP_TIME"], epoch));
  EXPECT_EQ(meta["START_TIME"], "2013-05-16T20:25:29.000");
  EXPECT_EQ(meta["STOP_TIME"], "2013-05-16T20:26:09.000");

  // Data (table 4-4, QUATERNION/ANGVEL): EPOCH Q1 Q2 Q3 QC ANGVEL_X ANGVEL_Y ANGVEL_Z.
  ASSERT_EQ(aem.data.size(), 5u);
  EXPECT_EQ(aem.data.front()[0], meta["START_TIME"]);
  EXPECT_EQ(aem.data.back()[0], meta["STOP_TIME"]);
  for (const auto& row : aem.data) {
    ASSERT_EQ(row.size(), 8u);
    EXPECT_TRUE(std::regex_match(row[0], epoch));
    double norm2 = 0;
    for (std::size_t i = 1; i < 8; ++i) {
      std::size_t used = 0;
      const double v = std::stod(row[i], &used);
      EXPECT_EQ(used, row[i].size());
      if (i <= 4) norm2 += v * v;
    }
    EXPECT_NEAR(norm2, 1.0, 1e-15);
  }
  // Row 0 is the identity: QC = 1 is the last quaternion column. Rates in deg/s.
  EXPECT_EQ(std::stod(aem.data[0][4]), 1.0);
  EXPECT_NEAR(std::stod(aem.data[0][5]), 0.01 * 180 / kPi, 1e-15);
}

// ---------------------------------------------------------------- round trip

TEST(AemWriter, RoundTripEveryValue) {
  // A tumbling body: Q(t) = Q0 ∘ exp(ω t) with ns-resolution times; continuous quaternion signs.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  AemExport data;
  data.object_name = "ROUND TRIP";
  data.creation_date = utc(2024, 1, 1, 0, 0, 0);
  const UtcInstant t0 = utc(2013, 5, 16, 20, 25, 29.0);
  const Quaternion4 q0 = Quaternion4(0.3, -0.5, 0.7, 0.1).normalized();
  const Eigen::Vector3d w(0.02, -0.9, 1.3);  // rad/s (tens of deg/s)
  for (int k = 0; k < 300; ++k) {
    const double t = 0.987654321 * k;
    data.time.push_back(t0.plus_seconds(t));
    data.q_body_to_ref.push_back(quaternion_multiply(q0, quaternion_from_rotation_vector(w * t)));
    data.omega_body_rad_s.push_back(w + magrec::test::random_vector<3>(g, rng) * 1e-3);
  }
  const fs::path dir = fresh_directory();
  const std::string path = (dir / "attitude.aem").string();
  write_aem(path, data);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1) << "temporary file left";

  const AemMessage m = read_aem(path);
  EXPECT_TRUE(m.warnings.empty());
  ASSERT_EQ(m.segments.size(), 1u);
  EXPECT_EQ(m.segments[0].metadata.object_name, "ROUND TRIP");
  EXPECT_EQ(m.segments[0].metadata.start, data.time.front());
  EXPECT_EQ(m.segments[0].metadata.stop, data.time.back());
  const AemBodyAttitude att = body_attitude(m.segments[0]);
  EXPECT_EQ(att.reference_frame, "TEMEOFDATE");
  ASSERT_EQ(att.time.size(), data.time.size());
  ASSERT_EQ(att.omega_body_rad_s.size(), data.time.size());
  double max_q = 0, max_w = 0;
  for (std::size_t k = 0; k < data.time.size(); ++k) {
    EXPECT_EQ(att.time[k], data.time[k]) << k;  // to the nanosecond
    // The series is continuous (steps of 0.78 rad in half-angle), so continuous_sign flips nothing.
    const Quaternion4& q_in = data.q_body_to_ref[k];
    for (int i = 0; i < 4; ++i) {
      max_q = std::max(max_q, std::abs(att.q_body_to_ref[k][i] - q_in[i]));
      EXPECT_NEAR(att.q_body_to_ref[k][i], q_in[i], 1e-12) << k << " " << i;
    }
    for (int i = 0; i < 3; ++i) {
      max_w = std::max(max_w, std::abs(att.omega_body_rad_s[k][i] - data.omega_body_rad_s[k][i]));
      EXPECT_NEAR(att.omega_body_rad_s[k][i], data.omega_body_rad_s[k][i], 1e-12) << k << " " << i;
    }
  }
  RecordProperty("max_quaternion_error", std::to_string(max_q));
  RecordProperty("max_omega_error_rad_s", std::to_string(max_w));
  fs::remove_all(dir);
}

TEST(AemWriter, ContinuousSignFlipsOnlyTheSign) {
  AemExport data;
  data.creation_date = utc(2024, 1, 1, 0, 0, 0);
  for (int k = 0; k < 6; ++k) {
    const Quaternion4 q = quaternion_from_rotation_vector(Eigen::Vector3d(0.0, 0.0, 0.1 * k));
    data.time.push_back(utc(2024, 1, 1, 0, 0, k));
    data.q_body_to_ref.push_back(k % 2 == 0 ? q : Quaternion4(-q));  // alternating signs
    data.omega_body_rad_s.push_back(Eigen::Vector3d::Zero());
  }
  const AemMessage m = parse_aem(format_aem(data));
  const auto& records = m.segments[0].records;
  for (std::size_t k = 0; k < records.size(); ++k) {
    const Eigen::Vector4d& q = *records[k].q_a2b_scalar_last;
    EXPECT_GT(q[3], 0.0) << k;  // all on the same side as the first (identity)
    if (k > 0) {
      EXPECT_GE(q.dot(*records[k - 1].q_a2b_scalar_last), 0.0);
    }
    // Same rotation as the input.
    const Eigen::Matrix3d c_in = quaternion_to_matrix(data.q_body_to_ref[k]);
    const Eigen::Matrix3d c_out = quaternion_to_matrix(Quaternion4(q[3], q[0], q[1], q[2]));
    EXPECT_LT((c_in - c_out).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(AemWriter, TimeDecimalsFollowTheTimes) {
  AemExport data;
  data.creation_date = utc(2024, 1, 1, 0, 0, 0);
  data.time = {utc(2024, 1, 1, 0, 0, 0), UtcInstant::from_ns_since_2000(utc(2024, 1, 1, 0, 0, 1).ns_since_2000() + 7)};
  data.q_body_to_ref = {Quaternion4(1, 0, 0, 0), Quaternion4(1, 0, 0, 0)};
  data.omega_body_rad_s = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  const std::string text = format_aem(data);
  EXPECT_NE(text.find("STOP_TIME = 2024-01-01T00:00:01.000000007\n"), std::string::npos) << text;
  EXPECT_EQ(parse_aem(text).segments[0].records[1].epoch, data.time[1]);
}

TEST(AemWriter, RejectsBadInput) {
  AemExport data;
  EXPECT_THROW((void)format_aem(data), InputError);  // nothing to write
  data.time = {utc(2024, 1, 1, 0, 0, 1), utc(2024, 1, 1, 0, 0, 0)};
  data.q_body_to_ref = {Quaternion4(1, 0, 0, 0), Quaternion4(1, 0, 0, 0)};
  data.omega_body_rad_s = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  EXPECT_THROW((void)format_aem(data), InputError);  // decreasing times
  std::swap(data.time[0], data.time[1]);
  data.q_body_to_ref[1] = Quaternion4::Zero();
  EXPECT_THROW((void)format_aem(data), InputError);  // zero quaternion
  data.q_body_to_ref[1] = Quaternion4(1, 0, 0, 0);
  data.omega_body_rad_s.pop_back();
  EXPECT_THROW((void)format_aem(data), InputError);  // sizes differ
  data.omega_body_rad_s.push_back(Eigen::Vector3d(std::nan(""), 0, 0));
  EXPECT_THROW((void)format_aem(data), InputError);  // not finite
  data.omega_body_rad_s.back() = Eigen::Vector3d::Zero();
  data.object_name = "TWO\nLINES";
  EXPECT_THROW((void)format_aem(data), InputError);
  data.object_name = "OK";
  try {
    write_aem("/nonexistent-dir/x.aem", data);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, "/nonexistent-dir/x.aem");
  }
}

TEST(AemObjectId, FromTleDesignator) {
  EXPECT_EQ(aem_object_id_from_tle("13015D"), "2013-015D");
  EXPECT_EQ(aem_object_id_from_tle("98067A"), "1998-067A");
  EXPECT_EQ(aem_object_id_from_tle("57001B"), "1957-001B");
  EXPECT_EQ(aem_object_id_from_tle("56001ABC"), "2056-001ABC");
  EXPECT_EQ(aem_object_id_from_tle(""), "UNKNOWN");
  EXPECT_EQ(aem_object_id_from_tle("1301D"), "UNKNOWN");
  EXPECT_EQ(aem_object_id_from_tle("13015d"), "UNKNOWN");
}

// ---------------------------------------------------------------- malformed input: file:line: field

struct BadCase {
  const char* name;
  std::string text;
  int line;
  const char* field;
};

std::string minimal(const std::string& meta_extra = "", const std::string& data = "2024-01-01T00:00:00 0 0 0 1\n",
                    const std::string& version = "2.0", const std::string& type = "QUATERNION") {
  return "CCSDS_AEM_VERS = " + version + "\nCREATION_DATE = 2024-01-01T00:00:00\nORIGINATOR = TEST\nMETA_START\n" +
         "OBJECT_NAME = X\nOBJECT_ID = UNKNOWN\nREF_FRAME_A = EME2000\nREF_FRAME_B = SC_BODY_1\nTIME_SYSTEM = UTC\n"
         "START_TIME = 2024-01-01T00:00:00\nSTOP_TIME = 2024-01-01T01:00:00\nATTITUDE_TYPE = " +
         type + "\n" + meta_extra + "META_STOP\nDATA_START\n" + data + "DATA_STOP\n";
}

TEST(AemReader, MalformedInputsNameFileLineAndField) {
  const std::string ok = minimal();
  ASSERT_NO_THROW((void)parse_aem(ok));
  std::string no_originator = ok;
  no_originator.replace(no_originator.find("ORIGINATOR = TEST\n"), 18, "");
  std::string no_stop = ok;
  no_stop.replace(no_stop.find("STOP_TIME = 2024-01-01T01:00:00\n"), 32, "");
  const std::vector<BadCase> cases = {
      {"empty", "", 0, ""},
      {"no version line", "CREATION_DATE = 2024-01-01T00:00:00\n", 1, ""},
      {"version 3", minimal("", "2024-01-01T00:00:00 0 0 0 1\n", "3.0"), 1, "CCSDS_AEM_VERS"},
      {"no originator", no_originator, 3, "ORIGINATOR"},
      {"unknown metadata keyword", minimal("COLOUR = RED\n"), 13, "COLOUR"},
      {"missing STOP_TIME", no_stop, 12, "STOP_TIME"},
      {"repeated keyword", minimal("OBJECT_NAME = Y\n"), 13, "OBJECT_NAME"},
      {"bad attitude type", minimal("", "2024-01-01T00:00:00 0 0 0 1\n", "2.0", "QUATERNIONS"), 12, "ATTITUDE_TYPE"},
      {"bad interpolation degree", minimal("INTERPOLATION_METHOD = LAGRANGE\nINTERPOLATION_DEGREE = 5.5\n"), 14,
       "INTERPOLATION_DEGREE"},
      {"v1 without ATTITUDE_DIR", minimal("QUATERNION_TYPE = LAST\n", "2024-01-01T00:00:00 0 0 0 1\n", "1.0"), 14,
       "ATTITUDE_DIR"},
      {"v1 without QUATERNION_TYPE", minimal("ATTITUDE_DIR = A2B\n", "2024-01-01T00:00:00 0 0 0 1\n", "1.0"), 14,
       "QUATERNION_TYPE"},
      {"bad ATTITUDE_DIR", minimal("ATTITUDE_DIR = AB\n"), 13, "ATTITUDE_DIR"},
      {"too few values", minimal("", "2024-01-01T00:00:00 0 0 1\n"), 15, ""},
      {"not a number", minimal("", "2024-01-01T00:00:00 0 0 x 1\n"), 15, "value 3"},
      {"bad epoch", minimal("", "2024-13-01T00:00:00 0 0 0 1\n"), 15, "epoch"},
      {"repeated epoch", minimal("", "2024-01-01T00:00:00 0 0 0 1\n2024-01-01T00:00:00 0 0 0 1\n"), 16, "epoch"},
      {"not unit", minimal("", "2024-01-01T00:00:00 0 0 0 1.01\n"), 15, "quaternion"},
      {"keyword in data", minimal("", "2024-01-01T00:00:00 0 0 0 1\nOBJECT_NAME = Y\n"), 16, ""},
      {"no data lines", minimal("", ""), 15, "DATA_STOP"},
      {"STOP before START",
       minimal("", "2024-01-01T00:00:00 0 0 0 1\n")
           .replace(minimal().find("STOP_TIME = 2024-01-01T01"), 25, "STOP_TIME = 2023-01-01T01"),
       11, "STOP_TIME"},
      {"no DATA_STOP", ok.substr(0, ok.find("DATA_STOP")), 15, "DATA_STOP"},
      {"no META_STOP", ok.substr(0, ok.find("META_STOP")), 12, "META_STOP"},
      {"header only", "CCSDS_AEM_VERS = 2.0\nCREATION_DATE = 2024-01-01T00:00:00\nORIGINATOR = T\n", 3, "META_START"},
      {"lower-case keyword", "CCSDS_AEM_VERS = 2.0\ncreation_date = 2024-01-01T00:00:00\n", 2, "creation_date"},
      {"bad creation date", "CCSDS_AEM_VERS = 2.0\nCREATION_DATE = yesterday\nORIGINATOR = T\nMETA_START\n", 2,
       "CREATION_DATE"},
  };
  for (const BadCase& c : cases) {
    try {
      (void)parse_aem(c.text, "case.aem");
      ADD_FAILURE() << c.name << ": no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().file, "case.aem") << c.name;
      EXPECT_EQ(e.where().line, c.line) << c.name << ": " << e.what();
      EXPECT_EQ(e.where().field, c.field) << c.name << ": " << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("case.aem:", 0), 0u) << c.name << ": " << e.what();
    }
  }
  EXPECT_THROW((void)read_aem("/nonexistent/file.aem"), InputError);
}

}  // namespace
}  // namespace magrec
