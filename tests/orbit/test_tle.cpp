// Tests of the TLE parser (include/magrec/orbit/tle.hpp): a table of malformed inputs, each with
// its specific error (location, field and words of the message); hand-decoded published sets; all
// sets of Vallado's SGP4-VER.TLE; a field-by-field cross-check against Debian's python3-sgp4
// parser run at test time; Alpha-5, day 366, the two-digit-year rule, exact epochs, nearest_tle.
// Units are those of the TLE format (deg, rev/day, rev/day², 1/Earth radii).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "common/angles.hpp"
#include "common/python_runner.hpp"
#include "magrec/core/error.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {
namespace {

using test::kDeg;

const std::string kTleDir = std::string(MAGREC_TEST_DATA_DIR) + "/tle/";

// The example set (checksums valid as published in /work/shared/examples).
const std::string kTitle = "AIST (SYNTHETIC ELEMENTS)";
const std::string kLine1 = "1 39133U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9992";
const std::string kLine2 = "2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109";

// The test's own checksum (mod-10 sum of digits of columns 1-68, '-' counts 1).
char checksum_digit(const std::string& line) {
  int sum = 0;
  for (std::size_t i = 0; i < 68 && i < line.size(); ++i) {
    if (line[i] >= '0' && line[i] <= '9') sum += line[i] - '0';
    if (line[i] == '-') sum += 1;
  }
  return static_cast<char>('0' + sum % 10);
}

// Replaces 1-based columns [first, first+text.size()) and recomputes column 69.
std::string edit(std::string line, int first, const std::string& text, bool fix_checksum = true) {
  line.replace(static_cast<std::size_t>(first - 1), text.size(), text);
  if (fix_checksum && line.size() >= 69) line[68] = checksum_digit(line);
  return line;
}

std::string set_text(const std::string& l1, const std::string& l2, const std::string& title = kTitle) {
  return (title.empty() ? "" : title + "\n") + l1 + "\n" + l2 + "\n";
}

struct BadCase {
  const char* label;
  std::string text;
  int line;                        // expected InputLocation::line
  std::string field;               // expected substring of InputLocation::field ("" = field must be empty)
  std::vector<std::string> words;  // substrings of the description
};

std::vector<BadCase> bad_cases() {
  const std::string l1 = kLine1, l2 = kLine2;
  std::vector<BadCase> c;
  c.push_back({"bad checksum line 1",
               set_text(edit(l1, 69, "7", false), l2),
               2,
               "column 69 (checksum)",
               {"bad checksum: expected 2, found 7"}});
  c.push_back({"bad checksum line 2",
               set_text(l1, edit(l2, 69, "0", false)),
               3,
               "column 69 (checksum)",
               {"bad checksum: expected 9, found 0"}});
  c.push_back({"checksum not a digit",
               set_text(edit(l1, 69, "X", false), l2),
               2,
               "column 69 (checksum)",
               {"must be a digit", "'X'"}});
  c.push_back({"short line 1",
               set_text(l1.substr(0, 60), l2),
               2,
               "columns 1-69 (line length)",
               {"short line: 60 characters", "69"}});
  c.push_back({"short line 2", set_text(l1, l2.substr(0, 50)), 3, "columns 1-69", {"short line: 50 characters"}});
  c.push_back({"checksum column missing",
               set_text(l1, l2.substr(0, 68) + "   "),
               3,
               "columns 1-69",
               {"68 characters", "checksum in column 69 is missing"}});
  c.push_back({"letter in inclination",
               set_text(l1, edit(l2, 9, " 64.87O0")),
               3,
               "columns 9-16 (inclination)",
               {"expected a decimal number", "' 64.87O0'"}});
  c.push_back({"letter in eccentricity",
               set_text(l1, edit(l2, 27, "0009O00")),
               3,
               "columns 27-33 (eccentricity)",
               {"seven digits", "implied leading decimal point", "'0009O00'"}});
  c.push_back({"letter in mean motion",
               set_text(l1, edit(l2, 53, "14.98OOOOOO")),
               3,
               "columns 53-63 (mean motion)",
               {"expected a decimal number"}});
  c.push_back({"letter in epoch day",
               set_text(edit(l1, 21, "136.5000000x"), l2),
               2,
               "columns 21-32 (epoch day of year)",
               {"expected a day of year", "'136.5000000x'"}});
  c.push_back({"letter in epoch year",
               set_text(edit(l1, 19, "1a"), l2),
               2,
               "columns 19-20 (epoch year)",
               {"two-digit year", "'1a'"}});
  c.push_back({"letter in B* mantissa",
               set_text(edit(l1, 54, " 5000x-4"), l2),
               2,
               "columns 54-61 (B* drag term)",
               {"five mantissa digits", "' 5000x-4'"}});
  c.push_back({"bad exponent sign in nddot",
               set_text(edit(l1, 45, " 00000*0"), l2),
               2,
               "columns 45-52 (second derivative of mean motion)",
               {"exponent sign", "column 51", "'*'"}});
  c.push_back({"letter in ndot",
               set_text(edit(l1, 34, " .0000O500"), l2),
               2,
               "columns 34-43 (first derivative of mean motion)",
               {"expected a decimal number"}});
  c.push_back({"letter in revolution number",
               set_text(l1, edit(l2, 64, " 41O9")),
               3,
               "columns 64-68 (revolution number)",
               {"expected digits", "' 41O9'"}});
  c.push_back({"letter in element set number",
               set_text(edit(l1, 65, " 9X9"), l2),
               2,
               "columns 65-68 (element set number)",
               {"expected digits"}});
  c.push_back({"ephemeris type letter",
               set_text(edit(l1, 63, "E"), l2),
               2,
               "column 63 (ephemeris type)",
               {"digit or a blank", "'E'"}});
  c.push_back({"classification", set_text(edit(l1, 8, "X"), l2), 2, "column 8 (classification)", {"U, C or S", "'X'"}});
  c.push_back(
      {"separator not blank", set_text(edit(l1, 9, "-"), l2), 2, "column 9 (separator)", {"expected a blank", "'-'"}});
  c.push_back({"line 1 number wrong (3)",
               set_text(edit(l1, 1, "3"), l2),
               2,
               "column 1 (line number)",
               {"expected line number 1", "'3'"}});
  c.push_back({"line 1 number wrong (3), no title",
               set_text(edit(l1, 1, "3"), l2, ""),
               1,
               "column 1 (line number)",
               {"expected line number 1", "'3'"}});
  c.push_back({"line 2 number wrong",
               set_text(l1, edit(l2, 1, "1")),
               3,
               "column 1 (line number)",
               {"expected line number 2", "'1'"}});
  c.push_back(
      {"line 2 first", set_text(l2, l1, ""), 1, "column 1 (line number)", {"line 2 without a preceding line 1"}});
  c.push_back({"mismatched catalogue numbers",
               set_text(l1, edit(l2, 3, "39134")),
               3,
               "columns 3-7 (catalogue number)",
               {"'39134' on line 2 does not match '39133' on line 1"}});
  c.push_back({"letter inside catalogue number",
               set_text(edit(l1, 3, "39A33"), edit(l2, 3, "39A33")),
               2,
               "columns 3-7 (catalogue number)",
               {"five digits or an Alpha-5", "'39A33'"}});
  c.push_back({"Alpha-5 with I",
               set_text(edit(l1, 3, "I0001"), edit(l2, 3, "I0001")),
               2,
               "columns 3-7 (catalogue number)",
               {"letter I", "I and O are excluded"}});
  c.push_back({"Alpha-5 with O",
               set_text(edit(l1, 3, "O0001"), edit(l2, 3, "O0001")),
               2,
               "columns 3-7 (catalogue number)",
               {"letter O"}});
  c.push_back({"day 366 in a non-leap year",
               set_text(edit(l1, 19, "13366.50000000"), l2),
               2,
               "columns 21-32 (epoch day of year)",
               {"day of year 366 does not exist in 2013", "not a leap year"}});
  c.push_back({"day 367 in a leap year",
               set_text(edit(l1, 19, "12367.00000000"), l2),
               2,
               "columns 21-32 (epoch day of year)",
               {"day of year 367 does not exist in 2012"}});
  c.push_back({"day 0",
               set_text(edit(l1, 19, "13000.50000000"), l2),
               2,
               "columns 21-32 (epoch day of year)",
               {"day of year 0 does not exist"}});
  c.push_back({"empty file", "", 0, "", {"empty input"}});
  c.push_back({"blank lines only", "\n  \n\r\n", 0, "", {"empty input"}});
  c.push_back({"comments only", "# nothing here\n#\n", 0, "", {"no two-line element set found"}});
  c.push_back({"missing line 2 at end of file", kTitle + "\n" + l1 + "\n", 2, "", {"missing line 2", "'39133'"}});
  c.push_back(
      {"missing line 2, blank line instead", kTitle + "\n" + l1 + "\n\n" + l2 + "\n", 3, "", {"missing line 2"}});
  c.push_back({"comment between line 1 and 2",
               l1 + "\n# note\n" + l2 + "\n",
               2,
               "column 1 (line number)",
               {"expected line number 2", "'#'"}});
  c.push_back(
      {"title at end of file", set_text(l1, l2, "") + "NEXT SAT\n", 3, "", {"ends after the title line 'NEXT SAT'"}});
  c.push_back({"two title lines",
               "SAT A\nSAT B\n" + l1 + "\n" + l2 + "\n",
               2,
               "",
               {"expected element line 1 after the title line 'SAT A'"}});
  c.push_back({"inclination above 180",
               set_text(l1, edit(l2, 9, "180.5000")),
               3,
               "columns 9-16 (inclination)",
               {"inclination 180.5 deg is out of range [0, 180]"}});
  c.push_back({"negative inclination",
               set_text(l1, edit(l2, 9, "-64.8700")),
               3,
               "columns 9-16 (inclination)",
               {"out of range"}});
  c.push_back({"node above 360",
               set_text(l1, edit(l2, 18, "361.0000")),
               3,
               "columns 18-25 (right ascension of the ascending node)",
               {"361 deg is out of range [0, 360]"}});
  c.push_back({"mean motion zero",
               set_text(l1, edit(l2, 53, " 0.00000000")),
               3,
               "columns 53-63 (mean motion)",
               {"must be positive"}});
  c.push_back({"mean motion negative",
               set_text(l1, edit(l2, 53, "-1.00000000")),
               3,
               "columns 53-63 (mean motion)",
               {"must be positive"}});
  c.push_back(
      {"blank mean motion", set_text(l1, edit(l2, 53, "           ")), 3, "columns 53-63 (mean motion)", {"blank"}});
  c.push_back({"characters after column 69 of line 1",
               set_text(l1 + " 0.0 1440.0 120.0", l2),
               2,
               "columns 70-86 (after the element set)",
               {"only whitespace may follow column 69"}});
  c.push_back({"text after column 69 of line 2",
               set_text(l1, l2 + "  hello"),
               3,
               "columns 70-76",
               {"three numbers", "'hello'"}});
  c.push_back({"two numbers after column 69 of line 2",
               set_text(l1, l2 + "  0.0  1440.0"),
               3,
               "columns 70-82",
               {"expected three numbers", "found 2"}});
  c.push_back({"four numbers after column 69 of line 2",
               set_text(l1, l2 + "  0.0  1440.0 120.0 5"),
               3,
               "columns 70-90",
               {"three numbers"}});
  c.push_back({"extra glued to the checksum",
               set_text(l1, l2 + "0.0 1440.0 120.0"),
               3,
               "columns 70-",
               {"only whitespace or the verification start/stop/step minutes"}});
  c.push_back({"error in the second set of a file",
               set_text(l1, l2) + "\n# second\n" + set_text(l1, edit(l2, 69, "1", false), "0 SECOND"),
               8,
               "column 69 (checksum)",
               {"bad checksum: expected 9, found 1"}});
  return c;
}

TEST(TleParser, MalformedInputsGiveTheirSpecificError) {
  const auto cases = bad_cases();
  ASSERT_GE(cases.size(), 20u);
  for (const BadCase& bad : cases) {
    SCOPED_TRACE(bad.label);
    try {
      (void)parse_tle_text(bad.text, "bad.tle");
      ADD_FAILURE() << "no error for: " << bad.label;
    } catch (const InputError& e) {
      if (std::getenv("MAGREC_PRINT_TLE_ERRORS") != nullptr) std::printf("%-40s | %s\n", bad.label, e.what());
      EXPECT_EQ(e.where().file, "bad.tle");
      EXPECT_EQ(e.where().line, bad.line) << e.what();
      if (bad.field.empty()) {
        EXPECT_EQ(e.where().field, "") << e.what();
      } else {
        EXPECT_NE(e.where().field.find(bad.field), std::string::npos) << "field '" << e.where().field << "'";
      }
      for (const std::string& w : bad.words)
        EXPECT_NE(e.description().find(w), std::string::npos) << "'" << w << "' not in: " << e.what();
      // The full message starts with `file:line: ` when there is a line.
      if (bad.line > 0) {
        EXPECT_EQ(std::string(e.what()).rfind("bad.tle:" + std::to_string(bad.line) + ": ", 0), 0u) << e.what();
      }
    }
  }
}

TEST(TleParser, IssueExampleMessage) {
  try {
    (void)parse_tle_text(set_text(edit(kLine1, 69, "7", false), kLine2), "aist.tle");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "aist.tle:2: column 69 (checksum): bad checksum: expected 2, found 7");
  }
}

TEST(TleParser, UnreadableFile) {
  try {
    (void)read_tle_file("/nonexistent/dir/x.tle");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, "/nonexistent/dir/x.tle");
    EXPECT_NE(e.description().find("cannot open"), std::string::npos);
  }
}

// The bundled example, decoded by hand from its columns.
TEST(TleParser, ExampleFileFields) {
  const auto sets = read_tle_file(kTleDir + "aist-2013-05-16-synthetic.tle");
  ASSERT_EQ(sets.size(), 1u);
  const Tle& t = sets[0];
  EXPECT_EQ(t.name, "AIST (SYNTHETIC ELEMENTS)");
  EXPECT_EQ(t.catalog_number, "39133");
  EXPECT_EQ(t.satnum, 39133);
  EXPECT_EQ(t.classification, 'U');
  EXPECT_EQ(t.international_designator, "13015D");
  EXPECT_EQ(t.epoch_year, 2013);
  EXPECT_EQ(t.epoch_day, 136.5);
  EXPECT_EQ(t.epoch, UtcInstant::from_calendar(2013, 5, 16, 12, 0, 0.0));
  EXPECT_DOUBLE_EQ(t.ndot_rev_per_day2, 0.000005);
  EXPECT_EQ(t.nddot_rev_per_day3, 0.0);
  EXPECT_DOUBLE_EQ(t.bstar_per_earth_radius, 0.5e-4);
  EXPECT_EQ(t.ephemeris_type, 0);
  EXPECT_EQ(t.element_set_number, 999);
  EXPECT_DOUBLE_EQ(t.inclination_deg, 64.87);
  EXPECT_DOUBLE_EQ(t.raan_deg, 123.4567);
  EXPECT_DOUBLE_EQ(t.eccentricity, 0.0009);
  EXPECT_DOUBLE_EQ(t.arg_perigee_deg, 200.0);
  EXPECT_DOUBLE_EQ(t.mean_anomaly_deg, 160.0);
  EXPECT_DOUBLE_EQ(t.mean_motion_rev_per_day, 14.98);
  EXPECT_EQ(t.revolution_number, 410);
  EXPECT_EQ(t.line1, kLine1);
  EXPECT_EQ(t.line2, kLine2);
  EXPECT_EQ(t.line_number, 2);
  EXPECT_FALSE(t.test_range.has_value());
  EXPECT_TRUE(t.checksums_ok);
}

// The classic first set of Vallado's verification file (Vanguard 1), decoded by hand.
TEST(TleParser, VanguardVerificationSetFields) {
  const std::string line2 =
      "2 00005  34.2682 348.7242 1859667 331.7664  19.3264 10.82419157413667     0.00      4320.0        360.00";
  const Tle t = parse_tle("1 00005U 58002B   00179.78495062  .00000023  00000-0  28098-4 0  4753", line2 + "\r\n");
  EXPECT_EQ(t.satnum, 5);
  EXPECT_EQ(t.catalog_number, "00005");
  EXPECT_EQ(t.international_designator, "58002B");
  EXPECT_EQ(t.epoch_year, 2000);
  EXPECT_DOUBLE_EQ(t.epoch_day, 179.78495062);
  // 2000 is a leap year: day 179 = 27 June; 0.78495062 day = 67819.733568 s exactly.
  EXPECT_EQ(t.epoch.ns_since_2000() - UtcInstant::from_calendar(2000, 6, 27, 0, 0, 0.0).ns_since_2000(),
            78495062LL * 864000LL);
  EXPECT_EQ(t.epoch.iso8601(6), "2000-06-27T18:50:19.733568Z");
  EXPECT_DOUBLE_EQ(t.ndot_rev_per_day2, 0.00000023);
  EXPECT_EQ(t.nddot_rev_per_day3, 0.0);
  EXPECT_DOUBLE_EQ(t.bstar_per_earth_radius, 0.28098e-4);
  EXPECT_EQ(t.element_set_number, 475);
  EXPECT_DOUBLE_EQ(t.inclination_deg, 34.2682);
  EXPECT_DOUBLE_EQ(t.raan_deg, 348.7242);
  EXPECT_DOUBLE_EQ(t.eccentricity, 0.1859667);
  EXPECT_DOUBLE_EQ(t.arg_perigee_deg, 331.7664);
  EXPECT_DOUBLE_EQ(t.mean_anomaly_deg, 19.3264);
  EXPECT_DOUBLE_EQ(t.mean_motion_rev_per_day, 10.82419157);
  EXPECT_EQ(t.revolution_number, 41366);
  ASSERT_TRUE(t.test_range.has_value());
  EXPECT_EQ(t.test_range->start_min, 0.0);
  EXPECT_EQ(t.test_range->stop_min, 4320.0);
  EXPECT_EQ(t.test_range->step_min, 360.0);
  // line2 keeps the extra columns, without the trailing CR LF.
  EXPECT_EQ(t.line2, line2);
}

TEST(TleParser, NegativeAndSignedImpliedExponentFields) {
  // From SGP4-VER.TLE: negative n-dot, negative nddot mantissa, negative B*.
  const Tle a = parse_tle("1 16925U 86065D   06151.67415771  .02550794 -30915-6  18784-3 0  4486",
                          "2 16925  62.0906 295.0239 5596327 245.1593  47.9690  4.88511875148616");
  EXPECT_DOUBLE_EQ(a.nddot_rev_per_day3, -0.30915e-6);
  EXPECT_DOUBLE_EQ(a.bstar_per_earth_radius, 0.18784e-3);
  const Tle b = parse_tle("1 21897U 92011A   06176.02341244 -.00001273  00000-0 -13525-3 0  3044",
                          "2 21897  62.1749 198.0096 7421690 253.0462  20.1561  2.01269994104880");
  EXPECT_DOUBLE_EQ(b.ndot_rev_per_day2, -0.00001273);
  EXPECT_DOUBLE_EQ(b.bstar_per_earth_radius, -0.13525e-3);
  // '+' exponent and '+' sign.
  const Tle c = parse_tle(edit(kLine1, 54, "+12345+1"), kLine2);
  EXPECT_DOUBLE_EQ(c.bstar_per_earth_radius, 1.2345);
}

TEST(TleParser, AllVerificationSetsParse) {
  const std::string path = kTleDir + "SGP4-VER.TLE";
  const auto sets = read_tle_file(path, TleParseOptions{.verify_checksums = false});
  ASSERT_EQ(sets.size(), 33u);
  int bad_checksum_sets = 0;
  for (const Tle& t : sets) {
    EXPECT_TRUE(t.test_range.has_value()) << t.satnum;
    EXPECT_EQ(t.line1.size(), 69u);
    if (!t.checksums_ok) ++bad_checksum_sets;
    EXPECT_TRUE(t.name.empty());
  }
  // The three made-up error-code sets 33333, 33334, 33335 carry copied (wrong) checksums.
  EXPECT_EQ(bad_checksum_sets, 3);
  EXPECT_EQ(sets.front().satnum, 5);
  EXPECT_EQ(sets.front().line_number, 3);
  EXPECT_EQ(sets.back().satnum, 20413);
  EXPECT_EQ(sets.back().test_range->start_min, 1844000.0);
  EXPECT_EQ(sets.back().test_range->stop_min, 1845100.0);
  EXPECT_EQ(sets.back().test_range->step_min, 5.0);
  // Set 11801 has a blank designator, blank ephemeris type and element number "   1".
  const auto it = std::find_if(sets.begin(), sets.end(), [](const Tle& t) { return t.satnum == 11801; });
  ASSERT_NE(it, sets.end());
  EXPECT_EQ(it->international_designator, "");
  EXPECT_EQ(it->ephemeris_type, 0);
  EXPECT_EQ(it->element_set_number, 1);
  EXPECT_EQ(it->revolution_number, 1);
  EXPECT_EQ(it->epoch_year, 1980);

  // With checksum verification (the default) the first made-up set is reported.
  try {
    (void)read_tle_file(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 100);
    EXPECT_EQ(e.description(), "bad checksum: expected 2, found 4");
  }
}

// Field-by-field comparison with Debian's python3-sgp4 parser (sgp4.api.Satrec.twoline2rv), which
// keeps the elements in radians and radians per minute.
TEST(TleParser, MatchesPythonSgp4Parser) {
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const Tle& t : read_tle_file(kTleDir + "SGP4-VER.TLE", TleParseOptions{.verify_checksums = false}))
    pairs.emplace_back(t.line1, t.line2.substr(0, 69));
  pairs.emplace_back(kLine1, kLine2);
  pairs.emplace_back(edit(edit(kLine1, 3, "A0001"), 19, "12366.99999999"), edit(kLine2, 3, "A0001"));
  pairs.emplace_back(edit(edit(kLine1, 3, "Z9999"), 19, "57001.12345678"), edit(kLine2, 3, "Z9999"));
  pairs.emplace_back(edit(edit(kLine1, 3, "J0123"), 19, "56060.00000001"), edit(kLine2, 3, "J0123"));
  std::string script =
      "import sys\n"
      "try:\n"
      "    from sgp4.api import Satrec\n"
      "except ImportError:\n"
      "    print('MISSING'); sys.exit(0)\n"
      "pairs = [\n";
  for (const auto& [a, b] : pairs) script += "  ('" + a + "', '" + b + "'),\n";
  script +=
      "]\n"
      "for a, b in pairs:\n"
      "    s = Satrec.twoline2rv(a, b)\n"
      "    print(repr(s.satnum), s.epochyr, repr(s.epochdays), repr(s.jdsatepoch), repr(s.jdsatepochF),\n"
      "          repr(s.ndot), repr(s.nddot), repr(s.bstar), repr(s.inclo), repr(s.nodeo), repr(s.ecco),\n"
      "          repr(s.argpo), repr(s.mo), repr(s.no_kozai), s.revnum, s.elnum)\n";
  const std::string output = test::run_python(script);
  if (output.find("MISSING") != std::string::npos) GTEST_SKIP() << "python3-sgp4 is not installed";
  const std::vector<double> v = test::parse_numbers(output);
  constexpr int kPerSet = 16;
  ASSERT_EQ(v.size(), pairs.size() * kPerSet) << output;
  constexpr double kXpdotp = 1440.0 / (2.0 * std::numbers::pi);  // rev/day per rad/min
  auto near_rel = [](double a, double b) { return std::abs(a - b) <= 1e-13 * std::max(1.0, std::abs(b)); };
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Tle t = parse_tle(pairs[k].first, pairs[k].second, "<py>", 1, {}, TleParseOptions{.verify_checksums = false});
    const double* p = &v[k * kPerSet];
    SCOPED_TRACE(pairs[k].first);
    EXPECT_EQ(static_cast<double>(t.satnum), p[0]);
    EXPECT_EQ(t.epoch_year % 100, static_cast<int>(p[1]));
    EXPECT_EQ(t.epoch_day, p[2]);
    // Epoch: python splits the Julian date; compare to 1 microsecond (its day-fraction arithmetic).
    const JulianDate jd = t.epoch.julian_date();
    EXPECT_NEAR((jd.whole - p[3]) + (jd.fraction - p[4]), 0.0, 1e-6 / 86400.0);
    EXPECT_TRUE(near_rel(t.ndot_rev_per_day2 / (kXpdotp * 1440.0), p[5])) << t.ndot_rev_per_day2 << " " << p[5];
    EXPECT_TRUE(near_rel(t.nddot_rev_per_day3 / (kXpdotp * 1440.0 * 1440.0), p[6]));
    EXPECT_TRUE(near_rel(t.bstar_per_earth_radius, p[7])) << t.bstar_per_earth_radius << " " << p[7];
    EXPECT_TRUE(near_rel(t.inclination_deg * kDeg, p[8]));
    EXPECT_TRUE(near_rel(t.raan_deg * kDeg, p[9]));
    EXPECT_TRUE(near_rel(t.eccentricity, p[10]));
    EXPECT_TRUE(near_rel(t.arg_perigee_deg * kDeg, p[11]));
    EXPECT_TRUE(near_rel(t.mean_anomaly_deg * kDeg, p[12]));
    EXPECT_TRUE(near_rel(t.mean_motion_rev_per_day / kXpdotp, p[13]));
    EXPECT_EQ(static_cast<double>(t.revolution_number), p[14]);
    EXPECT_EQ(static_cast<double>(t.element_set_number), p[15]);
  }
}

TEST(TleParser, Alpha5CatalogueNumbers) {
  EXPECT_EQ(decode_catalog_number("A0001"), 100001);
  EXPECT_EQ(decode_catalog_number("A0000"), 100000);
  EXPECT_EQ(decode_catalog_number("H9999"), 179999);
  EXPECT_EQ(decode_catalog_number("J0000"), 180000);  // I skipped
  EXPECT_EQ(decode_catalog_number("N0000"), 220000);
  EXPECT_EQ(decode_catalog_number("P0000"), 230000);  // O skipped
  EXPECT_EQ(decode_catalog_number("Z9999"), 339999);
  EXPECT_EQ(decode_catalog_number("99999"), 99999);
  EXPECT_EQ(decode_catalog_number("    5"), 5);
  EXPECT_THROW(decode_catalog_number("a0001"), InputError);
  EXPECT_THROW(decode_catalog_number("     "), InputError);
  const Tle t = parse_tle(edit(kLine1, 3, "A0001"), edit(kLine2, 3, "A0001"));
  EXPECT_EQ(t.satnum, 100001);
  EXPECT_EQ(t.catalog_number, "A0001");
  // Different Alpha-5 numbers on the two lines are a mismatch.
  EXPECT_THROW(parse_tle(edit(kLine1, 3, "A0001"), edit(kLine2, 3, "A0002")), InputError);
}

TEST(TleParser, Day366AndTwoDigitYears) {
  // 2012 is a leap year: day 366.5 is 31 December 12:00.
  const Tle leap = parse_tle(edit(kLine1, 19, "12366.50000000"), kLine2);
  EXPECT_EQ(leap.epoch, UtcInstant::from_calendar(2012, 12, 31, 12, 0, 0.0));
  // 2000 is a leap year (divisible by 400).
  EXPECT_EQ(parse_tle(edit(kLine1, 19, "00366.00000000"), kLine2).epoch,
            UtcInstant::from_calendar(2000, 12, 31, 0, 0, 0.0));
  EXPECT_THROW(parse_tle(edit(kLine1, 19, "13366.00000000"), kLine2), InputError);
  EXPECT_THROW(parse_tle(edit(kLine1, 19, "01366.00000000"), kLine2), InputError);
  struct YearCase {
    const char* yy;
    int year;
  };
  for (const YearCase& y : {YearCase{"57", 1957}, YearCase{"99", 1999}, YearCase{"00", 2000}, YearCase{"56", 2056},
                            YearCase{"13", 2013}, YearCase{"80", 1980}}) {
    const Tle t = parse_tle(edit(kLine1, 19, std::string(y.yy) + "001.00000000"), kLine2);
    EXPECT_EQ(t.epoch_year, y.year) << y.yy;
    EXPECT_EQ(t.epoch, UtcInstant::from_calendar(y.year, 1, 1, 0, 0, 0.0)) << y.yy;
  }
}

TEST(TleParser, EpochFractionIsExactToTheNanosecond) {
  // 0.12345678 day = 12345678 * 864000 ns; 0.99999999 day = 86400 s - 864 us.
  const Tle a = parse_tle(edit(kLine1, 19, "13136.12345678"), kLine2);
  EXPECT_EQ(a.epoch.ns_since_2000() - UtcInstant::from_calendar(2013, 5, 16, 0, 0, 0.0).ns_since_2000(),
            12345678LL * 864000LL);
  const Tle b = parse_tle(edit(kLine1, 19, "13136.99999999"), kLine2);
  EXPECT_EQ(UtcInstant::from_calendar(2013, 5, 17, 0, 0, 0.0).ns_since_2000() - b.epoch.ns_since_2000(), 864000LL);
  // Fewer fraction digits, leading blanks in the day.
  const Tle c = parse_tle(edit(kLine1, 19, "13  1.50000000"), kLine2);
  EXPECT_EQ(c.epoch, UtcInstant::from_calendar(2013, 1, 1, 12, 0, 0.0));
}

TEST(TleParser, SeveralSetsTitlesCommentsCrlfAndBom) {
  const std::string l1b = edit(edit(kLine1, 3, "39134"), 19, "13140.00000000");
  const std::string l2b = edit(kLine2, 3, "39134");
  const std::string text = "\xEF\xBB\xBF# header comment\r\n\r\n" + kTitle + "\r\n" + kLine1 + "\r\n" + kLine2 +
                           "   \r\n   \r\n  # between sets\r\n0 SECOND SAT  \r\n" + l1b + "\r\n" + l2b + "\r\n\r\n" +
                           l1b + "\r\n" + l2b;  // third: 2-line set without final newline
  const auto sets = parse_tle_text(text, "multi.tle");
  ASSERT_EQ(sets.size(), 3u);
  EXPECT_EQ(sets[0].name, kTitle);
  EXPECT_EQ(sets[0].line_number, 4);
  EXPECT_EQ(sets[0].line2, kLine2);
  EXPECT_EQ(sets[1].name, "SECOND SAT");
  EXPECT_EQ(sets[1].satnum, 39134);
  EXPECT_EQ(sets[1].line_number, 9);
  EXPECT_EQ(sets[2].name, "");
  EXPECT_EQ(sets[2].line_number, 12);
  EXPECT_EQ(sets[2].source, "multi.tle");
  EXPECT_EQ(sets[1].epoch, UtcInstant::from_calendar(2013, 5, 20, 0, 0, 0.0));
  // Trailing whitespace after column 69 is accepted on both lines.
  EXPECT_NO_THROW(parse_tle(kLine1 + " \t ", kLine2 + "      "));
}

TEST(TleParser, NearestTle) {
  std::vector<Tle> sets;
  for (const char* day : {"13136.00000000", "13138.00000000", "13140.00000000"})
    sets.push_back(parse_tle(edit(kLine1, 19, day), kLine2));
  const UtcInstant d136 = UtcInstant::from_calendar(2013, 5, 16, 0, 0, 0.0);
  EXPECT_EQ(&nearest_tle(sets, d136.plus_seconds(-1e6)), &sets[0]);
  EXPECT_EQ(&nearest_tle(sets, d136.plus_seconds(0.9 * 86400)), &sets[0]);
  EXPECT_EQ(&nearest_tle(sets, d136.plus_seconds(86400)), &sets[1]);  // tie: the later epoch
  EXPECT_EQ(&nearest_tle(sets, d136.plus_seconds(3.5 * 86400)), &sets[2]);
  EXPECT_EQ(&nearest_tle(sets, d136.plus_seconds(1e7)), &sets[2]);
  EXPECT_THROW(nearest_tle({}, d136), InputError);
}

}  // namespace
}  // namespace magrec
