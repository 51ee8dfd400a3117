// Bad coefficient tables and bad dates: each gives an InputError naming the file, the line and
// the column (or what is missing), never a crash or a silently wrong model.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "magrec/core/data_path.hpp"
#include "magrec/core/error.hpp"
#include "magrec/field/igrf.hpp"

namespace {
using magrec::IgrfModel;
using magrec::InputError;

const std::string kHeader =
    "# comment line\n"
    "c/s deg ord DGRF IGRF SV\n"
    "g/h n m 2015.0 2020.0 2020-25\n";
const std::string kGood = kHeader +
                          "g 1 0 -29441.46 -29404.8 5.7\n"
                          "g 1 1 -1501.77 -1450.9 7.4\n"
                          "h 1 1 4795.99 4652.5 -25.9\n";

struct BadCase {
  const char* name;
  std::string text;
  int line;             // expected line (0: not tied to one line)
  std::string message;  // a piece of the expected message (description or field)
};

TEST(IgrfInputErrors, GoodTableLoads) {
  const IgrfModel m = IgrfModel::from_text(kGood, "good.txt");
  EXPECT_EQ(m.max_degree(), 1);
  EXPECT_DOUBLE_EQ(m.valid_until(), 2025.0);
  EXPECT_NEAR(m.at(2022.0).g(1, 0), -29404.8 + 2.0 * 5.7, 1e-9);
  // Windows line ends and trailing blanks are fine.
  std::string crlf;
  for (char c : kGood) {
    if (c == '\n') crlf += " \r";
    crlf += c;
  }
  EXPECT_EQ(IgrfModel::from_text(crlf, "crlf.txt").max_degree(), 1);
}

TEST(IgrfInputErrors, MalformedTablesNameTheLine) {
  const std::vector<BadCase> cases = {
      {"letter in a number", kHeader + "g 1 0 -29441.46 -294o4.8 5.7\ng 1 1 1 2 3\nh 1 1 1 2 3\n", 4,
       "column 5 (2020.0)"},
      {"letter in the SV", kHeader + "g 1 0 1 2 x\n", 4, "column 6 (SV)"},
      {"short row", kHeader + "g 1 0 -29441.46 -29404.8\n", 4, "expected 3 values"},
      {"long row", kHeader + "g 1 0 1 2 3 4\n", 4, "found 4"},
      {"only g n m", kHeader + "g 1 0\n", 4, "expected 3 values"},
      {"wrong header", "# c\ng/h n 2015.0 2020.0 2020-25\n", 2, "header"},
      {"header without SV span", "g/h n m 2015.0 2020.0 2025.0\n", 1, "secular-variation span"},
      {"SV span not at last epoch", "g/h n m 2015.0 2020.0 2015-20\n", 1, "does not start at the last epoch"},
      {"epochs not increasing", "g/h n m 2020.0 2015.0 2015-20\n", 1, "epochs must increase"},
      {"epoch not a number", "g/h n m 2015.0 20x0.0 2020-25\n", 1, "header column 5"},
      {"data before header", "g 1 0 1 2 3\n", 1, "header"},
      {"bad g/h letter", kHeader + "q 1 0 1 2 3\n", 4, "expected 'g' or 'h'"},
      {"degree not a number", kHeader + "g one 0 1 2 3\n", 4, "column 2 (n)"},
      {"degree too high", kHeader + "g 99 0 1 2 3\n", 4, "column 2 (n)"},
      {"order above degree", kHeader + "g 1 2 1 2 3\n", 4, "column 3 (m)"},
      {"h of order 0", kHeader + "h 1 0 1 2 3\n", 4, "no h coefficient of order 0"},
      {"duplicate", kGood + "g 1 1 1 2 3\n", 7, "appears twice"},
      {"missing coefficient", kHeader + "g 1 0 1 2 3\ng 1 1 1 2 3\n", 0, "h(1,1) is missing"},
      {"missing higher-degree coefficient", kGood + "g 2 0 1 2 3\n", 0, "g(2,1) is missing"},
      {"empty", "", 0, "no header row"},
      {"header only", kHeader, 0, "no coefficient rows"},
  };
  for (const auto& c : cases) {
    try {
      IgrfModel::from_text(c.text, "bad.txt");
      ADD_FAILURE() << c.name << ": no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().file, "bad.txt") << c.name;
      EXPECT_EQ(e.where().line, c.line) << c.name << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << c.name << ": " << e.what();
      if (c.line > 0) {
        EXPECT_NE(std::string(e.what()).find("bad.txt:" + std::to_string(c.line) + ":"), std::string::npos)
            << c.name << ": " << e.what();
      }
    }
  }
}

TEST(IgrfInputErrors, MissingFile) {
  try {
    IgrfModel::from_file("/nonexistent/igrf99coeffs.txt");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, "/nonexistent/igrf99coeffs.txt");
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
  try {
    magrec::data_file("no-such-data-file.txt");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tried:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(MAGREC_SOURCE_DATA_DIR), std::string::npos) << e.what();
  }
}

TEST(IgrfInputErrors, DatesOutsideTheModelAreRejected) {
  const IgrfModel& m = IgrfModel::igrf14();
  EXPECT_DOUBLE_EQ(m.valid_from(), 1900.0);
  EXPECT_DOUBLE_EQ(m.valid_until(), 2030.0);
  EXPECT_NO_THROW(m.at(1900.0));
  EXPECT_NO_THROW(m.at(2030.0));
  for (double year : {1899.9, 2030.1, 1000.0, std::nan("")}) {
    try {
      m.at(year);
      ADD_FAILURE() << year << ": no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("outside the model's range 1900.0-2030.0"), std::string::npos) << e.what();
    }
  }
  const auto snap = m.at(2020.0);
  EXPECT_THROW(snap.field_geocentric(0.0, 1.0, 1.0), InputError);
  EXPECT_THROW(snap.field_geocentric(std::nan(""), 1.0, 1.0), InputError);
  EXPECT_THROW(snap.field_greenwich_nT(Eigen::Vector3d::Zero()), InputError);
}

}  // namespace

namespace {
TEST(DataFile, EnvironmentOverrideComesFirst) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("magrec-data-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  { std::ofstream(dir / "igrf14coeffs.txt") << "not a table\n"; }
  ::setenv("MAGREC_DATA_DIR", dir.c_str(), 1);
  EXPECT_EQ(magrec::data_file("igrf14coeffs.txt"), (dir / "igrf14coeffs.txt").string());
  // The override does not hide the other places for files it does not have.
  EXPECT_EQ(magrec::data_file("SOURCES.md"), std::string(MAGREC_SOURCE_DATA_DIR) + "/SOURCES.md");
  ::unsetenv("MAGREC_DATA_DIR");
  EXPECT_EQ(magrec::data_file("igrf14coeffs.txt"), std::string(MAGREC_SOURCE_DATA_DIR) + "/igrf14coeffs.txt");
  std::filesystem::remove_all(dir);
}
}  // namespace
