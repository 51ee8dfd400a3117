// CCSDS Attitude Ephemeris Message (AEM), KVN form: a writer of version 2.0 for magrec's attitude
// history and a reader of versions 1.0 and 2.0 (CCSDS 504.0-B-1, May 2008; 504.0-B-2, Jan 2024).
//
// Conventions (504.0-B-2 annex F2, F4, table 4-4, annex J):
// - The AEM quaternion (Q1, Q2, Q3, QC), scalar QC last, is the one "from frame A to frame B": the
//   rotation that carries the basis vectors of REF_FRAME_A onto those of REF_FRAME_B, so that
//   coordinates transform as X_B = M_BA X_A with M_BA as in annex F2.1. Version 2 has no
//   ATTITUDE_DIR and no QUATERNION_TYPE: the direction is always A to B and the order always
//   Q1 Q2 Q3 QC. Version 1 had ATTITUDE_DIR = A2B | B2A and QUATERNION_TYPE = FIRST | LAST.
// - Angular velocity (ANGVEL_X/Y/Z, deg/s) "from A to B" is that of frame B relative to frame A,
//   with components in the frame named by ANGVEL_FRAME (v2) or RATE_FRAME (v1).
// - magrec's quaternion Q = (Q0, Q1, Q2, Q3), scalar first, maps body components to TEME ones,
//   Y_teme = C(Q) x_body (docs/design.md §2.2). The columns of C(Q) are the body axes in TEME, i.e. Q is
//   the rotation carrying the TEME basis onto the body basis: with REF_FRAME_A = TEMEOFDATE and
//   REF_FRAME_B = SC_BODY_1 the AEM quaternion is the same rotation, (Q1, Q2, Q3, QC) =
//   (Q1, Q2, Q3, Q0), and M_BA = C(Q)ᵀ. The body angular velocity ω (B relative to TEME, components
//   in B) is written in deg/s with ANGVEL_FRAME = SC_BODY_1. The same holds with GCRF in place of
//   TEME (`magrec fit --frame GCRF`): Q then maps body components to GCRF ones.
// - REF_FRAME_A = TEMEOFDATE is the SANA celestial-body reference-frame name of SGP4's TEME (the
//   reader also accepts the older ODM name TEME). TIME_SYSTEM = UTC; epochs are written as
//   YYYY-MM-DDThh:mm:ss.fff (504.0-B-2 6.8.9) with as many decimals as the times need (up to 9).
//
// Every malformed input is an InputError `file:line: keyword: what is wrong`.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "magrec/frames/rotations.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

// ------------------------------------------------------------------------------------ reading

struct AemHeader {
  std::string version;                // CCSDS_AEM_VERS as written: "1.0" or "2.0"
  std::vector<std::string> comments;  // COMMENT lines of the header, without the keyword
  std::string classification;         // v2, optional
  std::string creation_date;          // as written
  std::string originator;
  std::string message_id;  // v2, optional
};

// A metadata block. Strings are as written (trimmed); empty when absent.
struct AemMetadata {
  std::vector<std::string> comments;
  std::string object_name, object_id, center_name;
  std::string ref_frame_a, ref_frame_b;
  std::string attitude_dir;  // v1: "A2B" or "B2A"; empty in v2 (always A2B)
  std::string time_system;
  std::string start_time, useable_start_time, useable_stop_time, stop_time;  // as written
  UtcInstant start, stop;                                                    // parsed
  std::string attitude_type;                                                 // e.g. "QUATERNION/ANGVEL"
  std::string quaternion_type;  // v1: "FIRST" or "LAST"; empty in v2 (always last)
  std::string euler_rot_seq;
  std::string angvel_frame;  // v2 ANGVEL_FRAME, or v1 RATE_FRAME (REF_FRAME_A / REF_FRAME_B)
  std::string interpolation_method;
  std::optional<int> interpolation_degree;
  int line = 0;  // of META_START
};

// One data line: the epoch and the numbers after it in file order, plus, for the quaternion
// attitude types, the decoded attitude in version-2 terms.
struct AemRecord {
  UtcInstant epoch;            // the time tag, on the segment's TIME_SYSTEM scale (UTC for magrec)
  std::vector<double> values;  // as written
  int line = 0;
  // Quaternion types only: the quaternion from REF_FRAME_A to REF_FRAME_B, (Q1, Q2, Q3, QC) in
  // this order, as written (not normalised), converted from v1's QUATERNION_TYPE / ATTITUDE_DIR.
  std::optional<Eigen::Vector4d> q_a2b_scalar_last;
  // QUATERNION/ANGVEL (v2) and QUATERNION/RATE (v1): angular velocity of B relative to A (deg/s),
  // components in the frame named by the segment's angvel_frame.
  std::optional<Eigen::Vector3d> angvel_deg_s;
};

struct AemSegment {
  AemMetadata metadata;
  std::vector<std::string> data_comments;  // COMMENT lines inside DATA_START..DATA_STOP
  std::vector<AemRecord> records;
};

struct AemMessage {
  AemHeader header;
  std::vector<AemSegment> segments;
  std::vector<std::string> warnings;  // tolerated deviations (e.g. v1 keywords in a v2 file)
  std::string source;
};

// Parses AEM KVN text (v1.0 or v2.0); `source` names it in messages. Checks: header first, every
// mandatory keyword present once, known keywords only, values of enumerated keywords, epochs
// increasing and inside START_TIME..STOP_TIME, the number of values per line for the attitude
// type, unit quaternions (|q| within 1e-3 of 1; files print few digits). Throws InputError.
AemMessage parse_aem(std::string_view text, std::string_view source = "<string>");
AemMessage read_aem(const std::string& path);

// An attitude history in magrec's convention, decoded from a quaternion segment.
struct AemBodyAttitude {
  std::string reference_frame;  // the non-body frame, e.g. "TEMEOFDATE" or "EME2000"
  std::vector<UtcInstant> time;
  std::vector<Quaternion4> q_body_to_ref;  // scalar first, unit, maps body to reference components
  // Body angular velocity relative to the reference frame, rad/s, body components; empty when
  // the segment has no angular velocity.
  std::vector<Eigen::Vector3d> omega_body_rad_s;
};

// Decodes a QUATERNION, QUATERNION/DERIVATIVE, QUATERNION/ANGVEL or QUATERNION/RATE segment in
// which one of the two frames is the body frame `body_frame` (either REF_FRAME_A or B): the
// quaternion is normalised, conjugated when the body is frame A, reordered scalar first; angular
// velocity is converted to rad/s and to body components (and sign) as needed. Throws InputError
// for another attitude type or when neither frame is `body_frame`.
AemBodyAttitude body_attitude(const AemSegment& segment, const std::string& body_frame = "SC_BODY_1",
                              const std::string& source = "<aem>");

// ------------------------------------------------------------------------------------ writing

// The frame an exported attitude is relative to: REF_FRAME_A = TEMEOFDATE (SGP4's TEME) or GCRF
// (the SANA name of the geocentric celestial reference frame, frames/teme_gcrf.hpp).
enum class AemReferenceFrame { kTeme, kGcrf };
// "TEME" / "GCRF" (case-insensitive) -> the enum; anything else is an InputError.
AemReferenceFrame aem_reference_frame_from_name(std::string_view name);
// The REF_FRAME_A value: "TEMEOFDATE" or "GCRF".
std::string aem_reference_frame_keyword(AemReferenceFrame frame);

// What magrec exports: the attitude of the body frame B relative to TEME or GCRF at increasing times.
struct AemExport {
  std::string object_name = "UNKNOWN";  // e.g. the TLE title line
  std::string object_id = "UNKNOWN";    // international designator YYYY-NNNP{PP} (see below)
  std::string originator = "MAGREC";
  std::string message_id;             // optional
  std::vector<std::string> comments;  // written as header COMMENT lines
  std::vector<std::string> metadata_comments;
  std::optional<UtcInstant> creation_date;  // default: now
  AemReferenceFrame reference_frame = AemReferenceFrame::kTeme;
  std::vector<UtcInstant> time;            // strictly increasing, at least 1
  std::vector<Quaternion4> q_body_to_ref;  // scalar first, maps B components to the reference frame (normalised here)
  std::vector<Eigen::Vector3d> omega_body_rad_s;  // B relative to the reference frame, B components; same size
  // The AEM quaternion sign is free (q and -q are one rotation); true flips signs so that
  // consecutive quaternions have a non-negative dot product, which interpolators need.
  bool continuous_sign = true;
};

// The AEM v2.0 KVN text: header, one segment with REF_FRAME_A = TEMEOFDATE or GCRF, REF_FRAME_B =
// SC_BODY_1, TIME_SYSTEM = UTC, ATTITUDE_TYPE = QUATERNION/ANGVEL, ANGVEL_FRAME = SC_BODY_1, and
// the lines `epoch Q1 Q2 Q3 QC ANGVEL_X ANGVEL_Y ANGVEL_Z` (deg/s), numbers with 17 significant
// digits so that doubles round-trip. Throws InputError for empty or mismatched arrays,
// non-increasing times, non-finite values, a zero quaternion, or a keyword value with a newline.
std::string format_aem(const AemExport& data);

// Writes format_aem() atomically (temporary file in the same directory, then rename): the
// function `magrec fit --aem FILE` calls. Throws InputError naming `path` when it cannot write.
void write_aem(const std::string& path, const AemExport& data);

// The AEM OBJECT_ID of a TLE international designator ("13015D" -> "2013-015D", years 57-99 ->
// 19xx, 00-56 -> 20xx); "UNKNOWN" when `tle_designator` is empty or not of that form.
std::string aem_object_id_from_tle(std::string_view tle_designator);

}  // namespace magrec
