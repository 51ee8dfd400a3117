// `mpirun --oversubscribe -np 3 magrec batch`: the sessions spread over the ranks give the same
// sessions.csv (but for wall times) and byte-identical reports as the threaded batch; started by
// mpirun without a plugin, magrec says so instead of running the batch once per rank.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "common/cli_runner.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;
const std::string kMpiExample = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16/session";

std::string mpi_manifest() {
  std::string m;
  const char* windows[][2] = {
      {"20:25", "20:40"}, {"21:00", "21:15"}, {"21:40", "21:55"}, {"22:10", "22:25"}, {"22:50", "23:05"}};
  for (int k = 0; k < 5; ++k)
    m += "[[session]]\nid = \"s" + std::to_string(k) + "\"\nmeasurements = \"" + kMpiExample +
         "/measurements.csv\"\ntle = \"" + kMpiExample + "/satellite.tle\"\nfrom = 2013-05-16T" + windows[k][0] +
         ":00Z\nto = 2013-05-16T" + windows[k][1] + ":00Z\n";
  return m;
}

// Every column but wall_s (the second-to-last; the last, error, is quoted).
std::string csv_without_wall_times(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  std::getline(in, line);
  out += line + "\n";
  while (std::getline(in, line)) {
    const std::size_t error = line.rfind(",\"");
    out += line.substr(0, line.rfind(',', error - 1)) + line.substr(error) + "\n";
  }
  return out;
}

class BatchMpi : public test::CliTest {};

TEST_F(BatchMpi, RanksGiveTheNumbersOfTheThreadedBatch) {
  const fs::path plugin = fs::path(MAGREC_CLI_PATH).parent_path() / "libmagrec_mpi.so";
  if (!fs::exists("/usr/bin/mpirun") || !fs::exists(plugin))
    GTEST_SKIP() << "no Open MPI (libopenmpi-dev, openmpi-bin)";
  write("m.toml", mpi_manifest());
  const auto threads =
      run("batch " + path("m.toml").string() + " --no-plot --threads 2 --out " + path("threads").string());
  ASSERT_EQ(threads.exit_code, 0) << threads.out << threads.err;
  // Root may run mpirun only when told so (CI containers run as root).
  const std::string mpirun =
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 /usr/bin/mpirun "
      "--oversubscribe -np 3 " +
      std::string(MAGREC_CLI_PATH) + " batch " + path("m.toml").string() + " --no-plot --out " + path("mpi").string() +
      " >" + path("mpi.out").string() + " 2>&1";
  const int status = std::system(mpirun.c_str());
  ASSERT_EQ(WEXITSTATUS(status), 0) << test::slurp(path("mpi.out"));
  const std::string log = test::slurp(path("mpi.out"));
  EXPECT_NE(log.find("over 3 MPI ranks"), std::string::npos) << log;
  EXPECT_EQ(std::count(log.begin(), log.end(), '['), 5) << log;  // one line per session, from rank 0 only
  EXPECT_EQ(csv_without_wall_times(test::slurp(path("mpi/sessions.csv"))),
            csv_without_wall_times(test::slurp(path("threads/sessions.csv"))));
  for (int k = 0; k < 5; ++k) {
    const std::string id = "s" + std::to_string(k);
    EXPECT_EQ(test::slurp(path("mpi/" + id + "/report.json")), test::slurp(path("threads/" + id + "/report.json")))
        << id;
  }
}

TEST_F(BatchMpi, StartedByMpirunWithoutThePluginItSaysSo) {
  write("m.toml", mpi_manifest());
  const std::string command = "OMPI_COMM_WORLD_SIZE=2 MAGREC_MPI_PLUGIN=/nonexistent/libmagrec_mpi.so " +
                              std::string(MAGREC_CLI_PATH) + " batch " + path("m.toml").string() + " --no-plot --out " +
                              path("y").string() + " >" + path("y.out").string() + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(command.c_str())), 3);
  const std::string log = test::slurp(path("y.out"));
  EXPECT_NE(log.find("started by mpirun with 2 ranks, but this magrec has no MPI plugin"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(path("y/s0")));
}

}  // namespace
}  // namespace magrec
