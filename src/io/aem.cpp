// CCSDS AEM (504.0-B-1 and -B-2) KVN reader and v2.0 writer; see include/magrec/io/aem.hpp for the
// frame and quaternion conventions (AEM quaternion from REF_FRAME_A to REF_FRAME_B, scalar last;
// magrec's Q scalar first, body to TEME). Angular velocity deg/s in files, rad/s in magrec.
#include "magrec/io/aem.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include <fmt/format.h>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/core/text.hpp"

namespace magrec {
namespace {

constexpr double kUnitTolerance = 1e-3;  // |‖q‖ − 1| accepted on reading (files print few digits)

// An epoch of 504.0-B-2 6.8.9: YYYY-MM-DDThh:mm:ss[.d...][Z] or YYYY-DDDThh:mm:ss[.d...][Z].
UtcInstant parse_epoch(std::string_view text) {
  text = trim(text);
  const bool day_of_year = text.size() >= 9 && text[4] == '-' && text.size() > 8 &&
                           std::isdigit(static_cast<unsigned char>(text[5])) &&
                           std::isdigit(static_cast<unsigned char>(text[6])) &&
                           std::isdigit(static_cast<unsigned char>(text[7])) && (text[8] == 'T' || text[8] == 't');
  if (!day_of_year) return UtcInstant::parse(text);
  int year = 0, day = 0;
  const auto year_ok = std::from_chars(text.data(), text.data() + 4, year);
  const auto day_ok = std::from_chars(text.data() + 5, text.data() + 8, day);
  if (year_ok.ec != std::errc() || year_ok.ptr != text.data() + 4 || day_ok.ec != std::errc() ||
      day_ok.ptr != text.data() + 8)
    throw InputError("not a YYYY-DDDThh:mm:ss epoch: '" + std::string(text) + "'");
  // The time of day, parsed on a reference date, gives the nanoseconds since midnight.
  const UtcInstant midnight = UtcInstant::parse("2000-01-01T00:00:00");
  const UtcInstant clock = UtcInstant::parse("2000-01-01T" + std::string(text.substr(9)));
  const std::int64_t ns_of_day = clock.ns_since_2000() - midnight.ns_since_2000();
  if (day < 1 || day > days_in_year(year)) throw InputError("day of year out of range in '" + std::string(text) + "'");
  return UtcInstant::from_year_day(year, day, ns_of_day);
}

// Expected number of values after the epoch for an attitude type, 0 if unknown.
int values_per_line(const std::string& type) {
  static const std::map<std::string, int> counts = {
      {"QUATERNION", 4},  {"QUATERNION/DERIVATIVE", 8},  {"QUATERNION/ANGVEL", 7},  {"QUATERNION/RATE", 7},
      {"EULER_ANGLE", 3}, {"EULER_ANGLE/DERIVATIVE", 6}, {"EULER_ANGLE/ANGVEL", 6}, {"EULER_ANGLE/RATE", 6},
      {"SPIN", 4},        {"SPIN/NUTATION", 7},          {"SPIN/NUTATION_MOM", 7}};
  const auto it = counts.find(type);
  return it == counts.end() ? 0 : it->second;
}

bool type_in_version(const std::string& type, int major) {
  static const std::set<std::string> v1 = {"QUATERNION",   "QUATERNION/DERIVATIVE", "QUATERNION/RATE",
                                           "EULER_ANGLE",  "EULER_ANGLE/RATE",      "SPIN",
                                           "SPIN/NUTATION"};
  static const std::set<std::string> v2 = {"QUATERNION",  "QUATERNION/DERIVATIVE",  "QUATERNION/ANGVEL",
                                           "EULER_ANGLE", "EULER_ANGLE/DERIVATIVE", "EULER_ANGLE/ANGVEL",
                                           "SPIN",        "SPIN/NUTATION",          "SPIN/NUTATION_MOM"};
  return major == 1 ? v1.contains(type) : v2.contains(type);
}

bool is_quaternion_type(const std::string& type) { return type.rfind("QUATERNION", 0) == 0; }

const std::set<std::string>& header_keywords() {
  static const std::set<std::string> k = {"CCSDS_AEM_VERS", "CLASSIFICATION", "CREATION_DATE", "ORIGINATOR",
                                          "MESSAGE_ID"};
  return k;
}
const std::set<std::string>& metadata_keywords() {
  static const std::set<std::string> k = {"OBJECT_NAME",          "OBJECT_ID",           "CENTER_NAME", "REF_FRAME_A",
                                          "REF_FRAME_B",          "ATTITUDE_DIR",        "TIME_SYSTEM", "START_TIME",
                                          "USEABLE_START_TIME",   "USEABLE_STOP_TIME",   "STOP_TIME",   "ATTITUDE_TYPE",
                                          "QUATERNION_TYPE",      "EULER_ROT_SEQ",       "RATE_FRAME",  "ANGVEL_FRAME",
                                          "INTERPOLATION_METHOD", "INTERPOLATION_DEGREE"};
  return k;
}

struct KeyValue {
  std::string value;
  int line = 0;
};

class Parser {
 public:
  Parser(std::string_view text, std::string_view source) : text_(text), source_(source) {}

  AemMessage run() {
    message_.source = source_;
    enum class State { kHeader, kBetween, kMetadata, kAfterMetadata, kData };
    State state = State::kHeader;
    bool saw_version = false;
    std::map<std::string, KeyValue> header;
    std::map<std::string, KeyValue> meta;
    int meta_line = 0;

    std::size_t pos = 0;
    int line_no = 0;
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos = 3;  // UTF-8 byte-order mark
    while (pos < text_.size()) {
      std::size_t end = text_.find('\n', pos);
      if (end == std::string_view::npos) end = text_.size();
      std::string_view raw = text_.substr(pos, end - pos);
      pos = end + 1;
      ++line_no;
      line_ = line_no;
      const std::string_view line = trim(raw);
      if (line.empty()) continue;

      const bool is_comment =
          line.substr(0, 7) == "COMMENT" && (line.size() == 7 || std::isspace(static_cast<unsigned char>(line[7])));
      const std::string comment = is_comment ? std::string(trim(line.substr(7))) : std::string();

      if (!saw_version) {
        const auto [key, value] = split_key_value(line);
        if (key != "CCSDS_AEM_VERS")
          fail("", "the first non-blank line must be CCSDS_AEM_VERS = 1.0 or 2.0 (504.0-B-2 4.2.2.3)");
        set_version(value);
        header[key] = {value, line_no};
        saw_version = true;
        continue;
      }

      switch (state) {
        case State::kHeader:
        case State::kBetween:
          if (is_comment) {
            if (state == State::kHeader) {
              message_.header.comments.push_back(comment);
            } else {
              fail("COMMENT", "comment outside a segment (allowed in the header, metadata and data sections)");
            }
          } else if (line == "META_START") {
            if (state == State::kHeader) finish_header(header);
            state = State::kMetadata;
            meta.clear();
            meta_line = line_no;
            segment_ = AemSegment{};
          } else if (state == State::kHeader) {
            const auto [key, value] = split_key_value(line);
            if (!header_keywords().contains(key)) {
              if (metadata_keywords().contains(key) || key == "DATA_START")
                fail(key, "metadata keyword before META_START");
              fail(key, "not an AEM header keyword");
            }
            if (header.contains(key)) fail(key, "given twice");
            header[key] = {value, line_no};
          } else {
            fail("", "expected META_START or the end of the file, got '" + std::string(line) + "'");
          }
          break;
        case State::kMetadata:
          if (is_comment) {
            if (!meta.empty()) fail("COMMENT", "comments are allowed only at the beginning of the metadata section");
            segment_.metadata.comments.push_back(comment);
          } else if (line == "META_STOP") {
            finish_metadata(meta, meta_line);
            state = State::kAfterMetadata;
          } else {
            const auto [key, value] = split_key_value(line);
            if (!metadata_keywords().contains(key)) {
              if (line == "DATA_START") fail("META_STOP", "missing before DATA_START");
              fail(key, "not an AEM metadata keyword");
            }
            if (meta.contains(key)) fail(key, "given twice in one metadata block");
            if (value.empty()) fail(key, "empty value");
            meta[key] = {value, line_no};
          }
          break;
        case State::kAfterMetadata:
          if (is_comment) {
            segment_.data_comments.push_back(comment);
          } else if (line == "DATA_START") {
            state = State::kData;
          } else {
            fail("DATA_START", "expected after META_STOP, got '" + std::string(line) + "'");
          }
          break;
        case State::kData:
          if (is_comment) {
            if (!segment_.records.empty())
              fail("COMMENT", "comments are allowed only at the beginning of the data section");
            segment_.data_comments.push_back(comment);
          } else if (line == "DATA_STOP") {
            finish_segment();
            state = State::kBetween;
          } else {
            parse_data_line(line);
          }
          break;
      }
    }
    if (!saw_version) fail_at(0, "", "empty file (no CCSDS_AEM_VERS line)");
    line_ = line_no;
    if (state == State::kHeader) fail("META_START", "no segment (the file ends after the header)");
    if (state == State::kMetadata) fail("META_STOP", "missing at the end of the file");
    if (state == State::kAfterMetadata) fail("DATA_START", "missing at the end of the file");
    if (state == State::kData) fail("DATA_STOP", "missing at the end of the file");
    return std::move(message_);
  }

 private:
  [[noreturn]] void fail(const std::string& field, const std::string& what) const { fail_at(line_, field, what); }
  [[noreturn]] void fail_at(int line, const std::string& field, const std::string& what) const {
    throw InputError(InputLocation{std::string(source_), line, field}, what);
  }
  void warn(int line, const std::string& what) {
    message_.warnings.push_back(fmt::format("{}:{}: {}", source_, line, what));
  }

  std::pair<std::string, std::string> split_key_value(std::string_view line) const {
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) fail("", "expected KEYWORD = value, got '" + std::string(line) + "'");
    std::string key(trim(line.substr(0, eq)));
    if (key.empty()) fail("", "missing keyword before '='");
    for (const char c : key) {
      if (!(std::isupper(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '_'))
        fail(key, "keywords are upper case letters, digits and underscores");
    }
    return {key, std::string(trim(line.substr(eq + 1)))};
  }

  void set_version(const std::string& value) {
    const auto dot = value.find('.');
    int major = 0;
    if (dot != std::string::npos) std::from_chars(value.data(), value.data() + dot, major);
    if (dot == std::string::npos || (major != 1 && major != 2) || value.size() == dot + 1 ||
        !std::all_of(value.begin() + static_cast<std::ptrdiff_t>(dot) + 1, value.end(),
                     [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
      fail("CCSDS_AEM_VERS", "unsupported version '" + value + "' (1.0 and 2.0 are read)");
    major_ = major;
    message_.header.version = value;
  }

  void finish_header(const std::map<std::string, KeyValue>& header) {
    for (const char* key : {"CREATION_DATE", "ORIGINATOR"}) {
      if (!header.contains(key)) fail_at(line_, key, "mandatory header keyword missing before META_START");
    }
    AemHeader& h = message_.header;
    h.creation_date = header.at("CREATION_DATE").value;
    try {
      (void)parse_epoch(h.creation_date);
    } catch (const InputError& e) {
      fail_at(header.at("CREATION_DATE").line, "CREATION_DATE", e.description());
    }
    h.originator = header.at("ORIGINATOR").value;
    if (h.originator.empty()) fail_at(header.at("ORIGINATOR").line, "ORIGINATOR", "empty value");
    for (const char* v2_only : {"CLASSIFICATION", "MESSAGE_ID"}) {
      if (header.contains(v2_only) && major_ == 1)
        warn(header.at(v2_only).line, std::string(v2_only) + " is a version 2 keyword in a version 1 file");
    }
    if (header.contains("CLASSIFICATION")) h.classification = header.at("CLASSIFICATION").value;
    if (header.contains("MESSAGE_ID")) h.message_id = header.at("MESSAGE_ID").value;
  }

  void finish_metadata(const std::map<std::string, KeyValue>& meta, int meta_line) {
    AemMetadata& m = segment_.metadata;
    m.line = meta_line;
    const auto get = [&](const char* key) -> std::string {
      return meta.contains(key) ? meta.at(key).value : std::string();
    };
    const auto line_of = [&](const char* key) { return meta.contains(key) ? meta.at(key).line : line_; };
    for (const char* key : {"OBJECT_NAME", "OBJECT_ID", "REF_FRAME_A", "REF_FRAME_B", "TIME_SYSTEM", "START_TIME",
                            "STOP_TIME", "ATTITUDE_TYPE"}) {
      if (!meta.contains(key))
        fail_at(line_, key,
                "mandatory metadata keyword missing (META_START at line " + std::to_string(meta_line) + ")");
    }
    m.object_name = get("OBJECT_NAME");
    m.object_id = get("OBJECT_ID");
    m.center_name = get("CENTER_NAME");
    m.ref_frame_a = get("REF_FRAME_A");
    m.ref_frame_b = get("REF_FRAME_B");
    m.time_system = to_upper(get("TIME_SYSTEM"));
    m.start_time = get("START_TIME");
    m.stop_time = get("STOP_TIME");
    m.useable_start_time = get("USEABLE_START_TIME");
    m.useable_stop_time = get("USEABLE_STOP_TIME");
    const auto epoch_of = [&](const char* key) {
      try {
        return parse_epoch(get(key));
      } catch (const InputError& e) {
        fail_at(line_of(key), key, e.description());
      }
    };
    m.start = epoch_of("START_TIME");
    m.stop = epoch_of("STOP_TIME");
    if (m.stop < m.start) fail_at(line_of("STOP_TIME"), "STOP_TIME", "before START_TIME");
    for (const char* key : {"USEABLE_START_TIME", "USEABLE_STOP_TIME"}) {
      if (meta.contains(key)) {
        const UtcInstant t = epoch_of(key);
        if (t < m.start || t > m.stop) fail_at(line_of(key), key, "outside START_TIME..STOP_TIME");
      }
    }

    std::string type = to_upper(get("ATTITUDE_TYPE"));
    std::replace(type.begin(), type.end(), ' ', '_');
    if (values_per_line(type) == 0)
      fail_at(line_of("ATTITUDE_TYPE"), "ATTITUDE_TYPE", "unknown attitude type '" + get("ATTITUDE_TYPE") + "'");
    if (!type_in_version(type, major_))
      warn(line_of("ATTITUDE_TYPE"), fmt::format("ATTITUDE_TYPE {} is not a version {} value", type, major_));
    m.attitude_type = type;

    m.attitude_dir = to_upper(get("ATTITUDE_DIR"));
    if (!m.attitude_dir.empty() && m.attitude_dir != "A2B" && m.attitude_dir != "B2A")
      fail_at(line_of("ATTITUDE_DIR"), "ATTITUDE_DIR", "must be A2B or B2A, got '" + get("ATTITUDE_DIR") + "'");
    m.quaternion_type = to_upper(get("QUATERNION_TYPE"));
    if (!m.quaternion_type.empty() && m.quaternion_type != "FIRST" && m.quaternion_type != "LAST")
      fail_at(line_of("QUATERNION_TYPE"), "QUATERNION_TYPE",
              "must be FIRST or LAST, got '" + get("QUATERNION_TYPE") + "'");
    if (major_ == 1) {
      if (m.attitude_dir.empty()) fail_at(line_, "ATTITUDE_DIR", "mandatory in a version 1 AEM (A2B or B2A)");
      if (is_quaternion_type(type) && m.quaternion_type.empty())
        fail_at(line_, "QUATERNION_TYPE", "mandatory in a version 1 AEM with quaternions (FIRST or LAST)");
      if (meta.contains("ANGVEL_FRAME"))
        warn(line_of("ANGVEL_FRAME"), "ANGVEL_FRAME is a version 2 keyword (v1: RATE_FRAME)");
    } else {
      if (meta.contains("ATTITUDE_DIR"))
        warn(line_of("ATTITUDE_DIR"), "ATTITUDE_DIR was removed in version 2 (504.0-B-2 annex J); honoured");
      if (meta.contains("QUATERNION_TYPE"))
        warn(line_of("QUATERNION_TYPE"), "QUATERNION_TYPE was removed in version 2 (504.0-B-2 annex J); honoured");
      if (meta.contains("RATE_FRAME"))
        warn(line_of("RATE_FRAME"), "RATE_FRAME is a version 1 keyword (v2: ANGVEL_FRAME)");
    }
    m.angvel_frame = meta.contains("ANGVEL_FRAME") ? get("ANGVEL_FRAME") : get("RATE_FRAME");
    m.euler_rot_seq = to_upper(get("EULER_ROT_SEQ"));
    m.interpolation_method = get("INTERPOLATION_METHOD");
    if (meta.contains("INTERPOLATION_DEGREE")) {
      const std::string v = get("INTERPOLATION_DEGREE");
      int degree = 0;
      const auto [ptr, ec] = std::from_chars(v.data(), v.data() + v.size(), degree);
      if (ec != std::errc() || ptr != v.data() + v.size() || degree < 0)
        fail_at(line_of("INTERPOLATION_DEGREE"), "INTERPOLATION_DEGREE",
                "must be a non-negative integer, got '" + v + "'");
      m.interpolation_degree = degree;
    } else if (meta.contains("INTERPOLATION_METHOD")) {
      warn(line_of("INTERPOLATION_METHOD"), "INTERPOLATION_METHOD without INTERPOLATION_DEGREE");
    }
  }

  void parse_data_line(std::string_view line) {
    const AemMetadata& m = segment_.metadata;
    if (line.find('=') != std::string_view::npos)
      fail("", "keyword line inside DATA_START..DATA_STOP: '" + std::string(line) + "'");
    const auto tokens = split_whitespace(line);
    AemRecord record;
    record.line = line_;
    try {
      record.epoch = parse_epoch(tokens.front());
    } catch (const InputError& e) {
      fail("epoch", e.description());
    }
    const int expected = values_per_line(m.attitude_type);
    if (static_cast<int>(tokens.size()) - 1 != expected)
      fail("", fmt::format("{} values after the epoch, ATTITUDE_TYPE {} has {}", tokens.size() - 1, m.attitude_type,
                           expected));
    for (std::size_t i = 1; i < tokens.size(); ++i) {
      const auto v = parse_finite_double(tokens[i]);
      if (!v) fail(fmt::format("value {}", i), "not a finite number: '" + std::string(tokens[i]) + "'");
      record.values.push_back(*v);
    }
    if (!segment_.records.empty() && record.epoch <= segment_.records.back().epoch)
      fail("epoch", "not after the previous line's epoch (504.0-B-2 4.2.4.8.1)");
    if ((record.epoch < m.start || record.epoch > m.stop) && !warned_span_) {
      warn(line_, "epoch outside START_TIME..STOP_TIME of its segment");
      warned_span_ = true;
    }
    if (is_quaternion_type(m.attitude_type)) decode_quaternion(record);
    segment_.records.push_back(std::move(record));
  }

  // Fills q_a2b_scalar_last and angvel_deg_s from the raw values.
  void decode_quaternion(AemRecord& record) const {
    const AemMetadata& m = segment_.metadata;
    const std::vector<double>& v = record.values;
    const bool scalar_first = m.quaternion_type == "FIRST";
    Eigen::Vector4d q =
        scalar_first ? Eigen::Vector4d(v[1], v[2], v[3], v[0]) : Eigen::Vector4d(v[0], v[1], v[2], v[3]);
    const double norm = q.norm();
    if (std::abs(norm - 1.0) > kUnitTolerance)
      fail("quaternion", fmt::format("not a unit quaternion (norm {:.6f})", norm));
    std::optional<Eigen::Vector3d> rate;
    if (m.attitude_type == "QUATERNION/ANGVEL" || m.attitude_type == "QUATERNION/RATE")
      rate = Eigen::Vector3d(v[4], v[5], v[6]);
    if (m.attitude_dir == "B2A") {
      // The line gives the rotation from B to A: its inverse goes from A to B, and the angular
      // velocity of A relative to B is minus that of B relative to A (same components frame).
      q.head<3>() = -q.head<3>();
      if (rate) rate = -*rate;
    }
    record.q_a2b_scalar_last = q;
    record.angvel_deg_s = rate;
  }

  void finish_segment() {
    if (segment_.records.empty()) fail("DATA_STOP", "no data lines in the segment");
    message_.segments.push_back(std::move(segment_));
    segment_ = AemSegment{};
    warned_span_ = false;
  }

  std::string_view text_;
  std::string_view source_;
  AemMessage message_;
  AemSegment segment_;
  int major_ = 2;
  int line_ = 0;
  bool warned_span_ = false;
};

bool names_body(const std::string& frame, const std::string& body_frame) {
  return to_upper(frame) == to_upper(body_frame);
}

// A KVN value: one line, no leading/trailing blanks.
std::string kvn_value(const std::string& value, const char* keyword) {
  if (value.find_first_of("\r\n") != std::string::npos)
    throw InputError(InputLocation{"<aem>", 0, keyword}, "value must be a single line");
  const std::string_view v = trim(value);
  return v.empty() ? std::string("UNKNOWN") : std::string(v);
}

std::string kvn_comment(const std::string& text) {
  if (text.find_first_of("\r\n") != std::string::npos)
    throw InputError(InputLocation{"<aem>", 0, "COMMENT"}, "a comment must be a single line");
  return "COMMENT " + std::string(trim(text)) + "\n";
}

// Decimals of second (3, 6 or 9) with which every time is exact.
int time_decimals(const std::vector<UtcInstant>& times) {
  int decimals = 3;
  for (const UtcInstant& t : times) {
    const std::int64_t ns = t.ns_since_2000();
    const std::int64_t sub_ms = ((ns % 1'000'000) + 1'000'000) % 1'000'000;
    if (sub_ms == 0) continue;
    if (sub_ms % 1000 == 0) {
      decimals = std::max(decimals, 6);
    } else {
      return 9;
    }
  }
  return decimals;
}

std::string epoch_text(const UtcInstant& t, int decimals) {
  std::string s = t.iso8601(decimals);
  if (!s.empty() && s.back() == 'Z') s.pop_back();
  return s;
}

}  // namespace

AemMessage parse_aem(std::string_view text, std::string_view source) { return Parser(text, source).run(); }

AemMessage read_aem(const std::string& path) {
  const std::string text = read_file_text(path, "AEM file");
  return parse_aem(text, path);
}

AemBodyAttitude body_attitude(const AemSegment& segment, const std::string& body_frame, const std::string& source) {
  const AemMetadata& m = segment.metadata;
  const InputLocation where{source, m.line, "ATTITUDE_TYPE"};
  if (!is_quaternion_type(m.attitude_type))
    throw InputError(where, "attitude type " + m.attitude_type + " is not a quaternion type");
  const bool body_is_b = names_body(m.ref_frame_b, body_frame);
  const bool body_is_a = names_body(m.ref_frame_a, body_frame);
  if (body_is_a == body_is_b)
    throw InputError(InputLocation{source, m.line, "REF_FRAME_A"}, "exactly one of REF_FRAME_A (" + m.ref_frame_a +
                                                                       ") and REF_FRAME_B (" + m.ref_frame_b +
                                                                       ") must be the body frame " + body_frame);
  AemBodyAttitude out;
  out.reference_frame = body_is_b ? m.ref_frame_a : m.ref_frame_b;
  const bool has_rate = m.attitude_type == "QUATERNION/ANGVEL" || m.attitude_type == "QUATERNION/RATE";
  // Which frame the rate components are in: "REF_FRAME_A"/"REF_FRAME_B" or a frame name.
  bool rate_in_b = true;
  if (has_rate) {
    const std::string f = to_upper(m.angvel_frame);
    if (f == "REF_FRAME_B" || f == to_upper(m.ref_frame_b)) {
      rate_in_b = true;
    } else if (f == "REF_FRAME_A" || f == to_upper(m.ref_frame_a)) {
      rate_in_b = false;
    } else {
      throw InputError(InputLocation{source, m.line, "ANGVEL_FRAME"},
                       "angular velocity frame '" + m.angvel_frame + "' is neither REF_FRAME_A nor REF_FRAME_B");
    }
  }
  for (const AemRecord& r : segment.records) {
    const Eigen::Vector4d q = r.q_a2b_scalar_last->normalized();
    // Rotation A -> B as magrec's scalar-first quaternion; C(q_a2b) has the B axes in A components.
    const Quaternion4 q_a2b(q[3], q[0], q[1], q[2]);
    // Body is B: Q = q_a2b maps body components to A ones. Body is A: Q is its inverse.
    const Quaternion4 q_body = body_is_b ? q_a2b : quaternion_conjugate(q_a2b);
    out.time.push_back(r.epoch);
    out.q_body_to_ref.push_back(q_body);
    if (has_rate) {
      Eigen::Vector3d w = *r.angvel_deg_s / kDegPerRad;  // rad/s, B relative to A
      // Components in B: X_B = M_BA X_A = C(q_a2b)ᵀ X_A.
      if (!rate_in_b) w = quaternion_to_matrix(q_a2b).transpose() * w;
      // Body is A: the body relative to the reference (B) is minus B relative to A; expressed in
      // body (A) components: X_A = C(q_a2b) X_B.
      if (body_is_a) w = -(quaternion_to_matrix(q_a2b) * w);
      out.omega_body_rad_s.push_back(w);
    }
  }
  return out;
}

AemReferenceFrame aem_reference_frame_from_name(std::string_view name) {
  std::string upper(name);
  for (char& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  if (upper == "TEME" || upper == "TEMEOFDATE") return AemReferenceFrame::kTeme;
  if (upper == "GCRF") return AemReferenceFrame::kGcrf;
  throw InputError(InputLocation{"<aem>", 0, "frame"},
                   fmt::format("unknown reference frame '{}': use TEME or GCRF", name));
}

std::string aem_reference_frame_keyword(AemReferenceFrame frame) {
  return frame == AemReferenceFrame::kGcrf ? "GCRF" : "TEMEOFDATE";
}

std::string format_aem(const AemExport& data) {
  const std::size_t n = data.time.size();
  const InputLocation where{"<aem>", 0, ""};
  if (n == 0) throw InputError(where, "no attitude to export");
  if (data.q_body_to_ref.size() != n || data.omega_body_rad_s.size() != n)
    throw InputError(where, fmt::format("{} times, {} quaternions, {} angular velocities: sizes differ", n,
                                        data.q_body_to_ref.size(), data.omega_body_rad_s.size()));
  for (std::size_t k = 1; k < n; ++k) {
    if (data.time[k] <= data.time[k - 1])
      throw InputError(where, fmt::format("time {} ({}) is not after the previous one", k, data.time[k].iso8601(9)));
  }
  const int decimals = time_decimals(data.time);
  const UtcInstant created = data.creation_date.value_or(UtcInstant::from_ns_since_2000(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count() -
      946'684'800'000'000'000LL));

  std::string out;
  out += "CCSDS_AEM_VERS = 2.0\n";
  for (const auto& c : data.comments) out += kvn_comment(c);
  out += "CREATION_DATE = " + epoch_text(created, 3) + "\n";
  out += "ORIGINATOR = " + kvn_value(data.originator, "ORIGINATOR") + "\n";
  if (!data.message_id.empty()) out += "MESSAGE_ID = " + kvn_value(data.message_id, "MESSAGE_ID") + "\n";
  out += "\nMETA_START\n";
  for (const auto& c : data.metadata_comments) out += kvn_comment(c);
  const std::string frame_a = aem_reference_frame_keyword(data.reference_frame);
  if (data.reference_frame == AemReferenceFrame::kTeme)
    out += "COMMENT Quaternion from TEMEOFDATE (SGP4's TEME) to SC_BODY_1 (principal axes of inertia),\n";
  else
    out += "COMMENT Quaternion from GCRF (IAU 2006/2000A from SGP4's TEME) to SC_BODY_1 (principal axes of inertia),\n";
  out += "COMMENT CCSDS 504.0-B-2 annex F2; angular velocity of SC_BODY_1 relative to " + frame_a + " in deg/s.\n";
  out += "OBJECT_NAME = " + kvn_value(data.object_name, "OBJECT_NAME") + "\n";
  out += "OBJECT_ID = " + kvn_value(data.object_id, "OBJECT_ID") + "\n";
  out += "CENTER_NAME = EARTH\n";
  out += "REF_FRAME_A = " + frame_a + "\n";
  out += "REF_FRAME_B = SC_BODY_1\n";
  out += "TIME_SYSTEM = UTC\n";
  out += "START_TIME = " + epoch_text(data.time.front(), decimals) + "\n";
  out += "STOP_TIME = " + epoch_text(data.time.back(), decimals) + "\n";
  out += "ATTITUDE_TYPE = QUATERNION/ANGVEL\n";
  out += "ANGVEL_FRAME = SC_BODY_1\n";
  out += "META_STOP\n\nDATA_START\n";
  Eigen::Vector4d previous = Eigen::Vector4d::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const Quaternion4& q_in = data.q_body_to_ref[k];
    const Eigen::Vector3d& w = data.omega_body_rad_s[k];
    const double norm = q_in.norm();
    if (!q_in.allFinite() || !(norm > 0.0))
      throw InputError(where, fmt::format("quaternion {} is zero or not finite", k));
    if (!w.allFinite()) throw InputError(where, fmt::format("angular velocity {} is not finite", k));
    // magrec's Q (B -> reference components) is the rotation reference -> B of annex F2: same components,
    // scalar moved last.
    Eigen::Vector4d q(q_in[1] / norm, q_in[2] / norm, q_in[3] / norm, q_in[0] / norm);
    if (data.continuous_sign && k > 0 && q.dot(previous) < 0.0) q = -q;
    previous = q;
    const Eigen::Vector3d w_deg_s = w * kDegPerRad;
    out += fmt::format("{} {: .16e} {: .16e} {: .16e} {: .16e} {: .16e} {: .16e} {: .16e}\n",
                       epoch_text(data.time[k], decimals), q[0], q[1], q[2], q[3], w_deg_s[0], w_deg_s[1], w_deg_s[2]);
  }
  out += "DATA_STOP\n";
  return out;
}

void write_aem(const std::string& path, const AemExport& data) {
  std::string text;
  try {
    text = format_aem(data);
  } catch (const InputError& e) {
    throw InputError(InputLocation{path, 0, e.where().field}, e.description());
  }
  write_file_atomically(path, text);
}

std::string aem_object_id_from_tle(std::string_view tle_designator) {
  const std::string_view d = trim(tle_designator);
  if (d.size() < 6 || d.size() > 8) return "UNKNOWN";
  for (std::size_t i = 0; i < 5; ++i) {
    if (!std::isdigit(static_cast<unsigned char>(d[i]))) return "UNKNOWN";
  }
  for (std::size_t i = 5; i < d.size(); ++i) {
    if (!std::isupper(static_cast<unsigned char>(d[i]))) return "UNKNOWN";
  }
  const int yy = (d[0] - '0') * 10 + (d[1] - '0');
  const int year = yy >= 57 ? 1900 + yy : 2000 + yy;
  return fmt::format("{}-{}{}", year, d.substr(2, 3), d.substr(5));
}

}  // namespace magrec
