// Tests of the ingest options in FIT.toml ([input], [orbit], TOML native date-times, fix values
// checked) and of the output-path checks made before any work (output_paths.hpp).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "magrec/core/error.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/output_paths.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;

std::string config_error(const std::string& text) {
  try {
    (void)parse_fit_config(text, "FIT.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(IngestConfig, InputAndOrbitSections) {
  const FitConfig c = parse_fit_config(
      "[input]\ncolumns = \"time=utc,h1=mag_x,h2=mag_y,h3=mag_z\"\nunits = \"mG\"\ntime_format = \"unix\"\n"
      "skip_bad_rows = true\n[orbit]\nnorad = 52191\nname = \"SUCHAI-3\"\n",
      "FIT.toml");
  EXPECT_EQ(c.input.columns.at("time"), "utc");
  EXPECT_EQ(c.input.columns.at("h3"), "mag_z");
  EXPECT_EQ(c.input.unit, "mG");
  EXPECT_EQ(c.input.time_format, TimeFormat::kUnix);
  EXPECT_TRUE(c.input.skip_bad_rows);
  EXPECT_EQ(c.orbit.norad, 52191);
  EXPECT_EQ(c.orbit.name, "SUCHAI-3");
  const FitConfig t = parse_fit_config("[input.columns]\ntime = \"utc\"\nh1 = \"mx\"\n", "FIT.toml");
  EXPECT_EQ(t.input.columns.at("h1"), "mx");
  EXPECT_NE(config_error("[input]\nunits = \"gauss\"\n").find("FIT.toml:2: input.units"), std::string::npos);
  EXPECT_NE(config_error("[input]\ncolumns = \"h9=x\"\n").find("FIT.toml:2: input.columns"), std::string::npos);
  EXPECT_NE(config_error("[input]\ntime_format = \"gps\"\n").find("unknown time format"), std::string::npos);
  EXPECT_NE(config_error("[orbit]\nnorad = -3\n").find("orbit.norad"), std::string::npos);
}

TEST(IngestConfig, NativeDateTimesAndFixChecks) {
  const FitConfig c = parse_fit_config("[fit]\nfrom = 2013-05-16T20:30:00.5Z\nto = 2013-05-17\n", "FIT.toml");
  ASSERT_TRUE(c.from && c.to);
  EXPECT_EQ(*c.from, UtcInstant::from_calendar(2013, 5, 16, 20, 30, 0.5));
  EXPECT_EQ(*c.to, UtcInstant::from_calendar(2013, 5, 17, 0, 0, 0.0));
  EXPECT_NE(config_error("[fit]\nfrom = 2013-05-16T20:30:00+02:00\n").find("times must be UTC"), std::string::npos);
  EXPECT_NE(config_error("[fit]\nfrom = 5\n").find("must be a date-time"), std::string::npos);
  EXPECT_NE(config_error("[fit]\nfix = \"lambda=-1\"\n").find("FIT.toml:2: fit.fix"), std::string::npos);
  EXPECT_NE(config_error("[fit]\nfix = \"lambda=1,lambda=2\"\n").find("given twice"), std::string::npos);
}

fs::path fresh_out_directory() {
  std::string pattern = (fs::temp_directory_path() / "magrec_out_XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  return fs::path(pattern);
}

std::string path_error(void (*check)(const std::string&, std::string_view), const std::string& path,
                       const char* option) {
  try {
    check(path, option);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(IngestConfig, InertiaInKgM2AndTheDipoleInSI) {
  const FitConfig one = parse_fit_config("[fit]\ninertia_kg_m2 = 0.0385\nfix = \"m2=0.003\"\n", "FIT.toml");
  ASSERT_TRUE(one.inertia.has_value());
  EXPECT_FALSE(one.inertia->full);
  EXPECT_EQ(one.inertia->I1_kg_m2(), 0.0385);
  EXPECT_EQ(*one.options.fixed.by_name.at("m2"), 0.003);  // converted by the pipeline, with I1
  const FitConfig three = parse_fit_config("[fit]\ninertia_kg_m2 = [0.03, 0.04, 0.02]\n", "FIT.toml");
  ASSERT_TRUE(three.inertia && three.inertia->full);
  EXPECT_EQ(three.inertia->moments_kg_m2[1], 0.04);
  EXPECT_FALSE(parse_fit_config("[fit]\nseed = 1\n", "FIT.toml").inertia.has_value());
  for (const char* bad : {"[fit]\ninertia_kg_m2 = [0.03, 0.01, 0.01]\n", "[fit]\ninertia_kg_m2 = -1\n",
                          "[fit]\ninertia_kg_m2 = [0.03, 0.04]\n", "[fit]\ninertia_kg_m2 = \"0.03\"\n"}) {
    const std::string e = config_error(bad);
    EXPECT_NE(e.find("FIT.toml:2"), std::string::npos) << e;
    EXPECT_NE(e.find("inertia_kg_m2"), std::string::npos) << e;
  }
}

TEST(OutputPaths, CheckedBeforeAnyWork) {
  const fs::path dir = fresh_out_directory();
  const std::string file = (dir / "a-file").string();
  std::ofstream(file) << "x";
  EXPECT_EQ(path_error(prepare_output_directory, (dir / "new" / "sub").string(), "--out"), "");
  EXPECT_TRUE(fs::is_directory(dir / "new" / "sub"));
  EXPECT_NE(path_error(prepare_output_directory, file, "--out").find("--out: '" + file + "' is a file"),
            std::string::npos);
  EXPECT_NE(path_error(prepare_output_directory, file + "/sub", "--out").find("--out: cannot create"),
            std::string::npos);
  EXPECT_EQ(path_error(check_output_file, (dir / "x.aem").string(), "--aem"), "");
  EXPECT_NE(path_error(check_output_file, dir.string(), "--aem").find("is a directory"), std::string::npos);
  EXPECT_NE(path_error(check_output_file, file + "/x.aem", "--aem").find("is a file, not a directory"),
            std::string::npos);
  if (::geteuid() != 0) {  // root writes anywhere
    const fs::path locked = dir / "locked";
    fs::create_directory(locked);
    fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_NE(path_error(prepare_output_directory, locked.string(), "--out").find("cannot write"), std::string::npos);
    fs::permissions(locked, fs::perms::owner_all);
  }
  // Stale figures of an earlier run are removed, nothing else.
  for (const char* name : {"fit.png", "fit.pdf", "correlation.png", "report.json"}) std::ofstream(dir / name) << "x";
  EXPECT_EQ(remove_stale_figures(dir.string()), (std::vector<std::string>{"fit.png", "fit.pdf", "correlation.png"}));
  EXPECT_TRUE(fs::exists(dir / "report.json"));
  EXPECT_FALSE(fs::exists(dir / "fit.png"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace magrec
