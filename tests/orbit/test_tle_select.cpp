// Tests of select_tle_object and check_tle_epoch_near (include/magrec/orbit/tle.hpp): a
// multi-object file is refused without a selector, with its objects listed; --norad and --name
// pick one object; a selector matching nothing names what the file holds. The element sets are
// the AIST example's, with the catalogue number changed (checksums recomputed by hand rule:
// digits summed, '-' counts 1, modulo 10).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "magrec/core/error.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {
namespace {

const std::string kAist =
    "AIST\n"
    "1 39133U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9992\n"
    "2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109\n"
    "AIST\n"
    "1 39133U 13015D   13137.50000000  .00000500  00000-0  50000-4 0  9993\n"
    "2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109\n";
const std::string kOther =
    "OTHER SAT\n"
    "1 39134U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9993\n"
    "2 39134  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4100\n";

std::string error_of(const std::vector<Tle>& sets, const TleSelector& s) {
  try {
    (void)select_tle_object(sets, s, "sats.tle");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TleSelect, OneObjectNeedsNoSelector) {
  const std::vector<Tle> sets = parse_tle_text(kAist, "aist.tle");
  ASSERT_EQ(sets.size(), 2u);
  EXPECT_EQ(select_tle_object(sets, {}, "aist.tle").size(), 2u);
}

TEST(TleSelect, SeveralObjectsAreRefusedWithoutASelector) {
  const std::vector<Tle> sets = parse_tle_text(kAist + kOther, "sats.tle");
  const std::string e = error_of(sets, {});
  EXPECT_NE(e.find("sats.tle: the file holds element sets of 2 objects"), std::string::npos) << e;
  EXPECT_NE(e.find("39133 AIST (2 sets); 39134 OTHER SAT (1 set)"), std::string::npos) << e;
  EXPECT_NE(e.find("--norad N or --name TEXT"), std::string::npos) << e;
}

TEST(TleSelect, NoradAndNameSelect) {
  const std::vector<Tle> sets = parse_tle_text(kAist + kOther, "sats.tle");
  TleSelector by_number;
  by_number.norad = 39134;
  const std::vector<Tle> other = select_tle_object(sets, by_number, "sats.tle");
  ASSERT_EQ(other.size(), 1u);
  EXPECT_EQ(other[0].satnum, 39134);
  TleSelector by_name;
  by_name.name = "aist";
  const std::vector<Tle> aist = select_tle_object(sets, by_name, "sats.tle");
  ASSERT_EQ(aist.size(), 2u);
  EXPECT_EQ(aist[1].satnum, 39133);
  TleSelector missing;
  missing.norad = 12345;
  const std::string e = error_of(sets, missing);
  EXPECT_NE(e.find("--norad: no element set with catalogue number 12345"), std::string::npos) << e;
  EXPECT_NE(e.find("39133 AIST"), std::string::npos) << e;
  TleSelector both_names;
  both_names.name = "s";  // in "AIST" and "OTHER SAT"
  EXPECT_NE(error_of(sets, both_names).find("2 objects"), std::string::npos);
}

TEST(TleSelect, EpochFarFromTheSessionIsRefused) {
  const Tle tle = parse_tle_text(kAist, "aist.tle").front();  // epoch 2013-05-16T12:00Z
  EXPECT_NO_THROW(check_tle_epoch_near(tle, UtcInstant::from_calendar(2013, 6, 14, 12, 0, 0.0)));  // 29 days
  try {
    check_tle_epoch_near(tle, UtcInstant::from_calendar(2015, 5, 16, 12, 0, 0.0));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 2);
    EXPECT_NE(std::string(e.what()).find("730.0 days from the session"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace magrec
