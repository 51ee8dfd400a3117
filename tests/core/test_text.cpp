// The parsers' shared text helpers (core/text.hpp): what counts as white space, how bytes outside
// printable ASCII appear in messages, and that case changes leave every other byte alone.
#include <gtest/gtest.h>

#include <string>

#include "magrec/core/text.hpp"

namespace magrec {
namespace {

TEST(Text, TrimRemovesEveryAsciiWhiteSpaceAtBothEndsOnly) {
  EXPECT_EQ(trim(" \t\r\n\v\f a b \r\n"), "a b");
  EXPECT_EQ(trim("a"), "a");
  EXPECT_EQ(trim(" \r\n"), "");
  EXPECT_EQ(trim(""), "");
  // A UTF-8 no-break space (C2 A0) is not ASCII white space: kept, so a parser reports it.
  EXPECT_EQ(trim("\xc2\xa0"
                 "1"),
            "\xc2\xa0"
            "1");
}

TEST(Text, QuotedShowsNonPrintableBytesInHexAndCutsLongText) {
  EXPECT_EQ(quoted_text("1e400"), "'1e400'");
  EXPECT_EQ(quoted_text(std::string("a\0b", 3)), "'a\\x00b'");
  EXPECT_EQ(quoted_text("\xef\xbb\xbftime"), "'\\xef\\xbb\\xbftime'");  // a UTF-8 byte-order mark
  EXPECT_EQ(quoted_text("x\r"), "'x\\x0d'");
  const std::string forty_one(41, 'x');
  EXPECT_EQ(quoted_text(forty_one), "'" + std::string(40, 'x') + "...'");
  EXPECT_EQ(quoted_text(forty_one, 41), "'" + forty_one + "'");
  EXPECT_EQ(quoted_text("abc", 2), "'ab...'");
}

TEST(Text, CaseChangesTouchOnlyAsciiLetters) {
  EXPECT_EQ(to_upper("Quaternion_Type = first 2"), "QUATERNION_TYPE = FIRST 2");
  EXPECT_EQ(to_lower("TIME,H1"), "time,h1");
  EXPECT_EQ(to_upper("\xc3\xa9"), "\xc3\xa9");  // é in UTF-8 is not changed byte by byte
}

}  // namespace
}  // namespace magrec
