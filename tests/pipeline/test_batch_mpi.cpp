// `mpirun --oversubscribe -np 3 magrec batch --joint ...`: the sessions spread over the ranks give
// the same sessions.csv (but for wall times) and byte-identical reports as the threaded batch, and
// the joint fit with its sessions' integrations spread over 3 ranks, and again over 2 (on the same
// sessions, resumed), a joint.json byte-identical to the threaded one; started by mpirun without
// a plugin, magrec says so instead of running the batch once per rank.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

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

// `mpirun --oversubscribe -np R magrec batch ... --out DIR` as root may (CI containers run as root).
std::string mpirun_batch(int ranks, const std::string& arguments, const fs::path& log) {
  return "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
         "/usr/bin/mpirun --oversubscribe -np " +
         std::to_string(ranks) + " " + std::string(MAGREC_CLI_PATH) + " batch " + arguments + " >" + log.string() +
         " 2>&1";
}

const std::string kMpiJoint = " --joint lambda,mu,gamma,alpha,beta";

TEST_F(BatchMpi, RanksGiveTheNumbersOfTheThreadedBatch) {
  const fs::path plugin = fs::path(MAGREC_CLI_PATH).parent_path() / "libmagrec_mpi.so";
  if (!fs::exists("/usr/bin/mpirun") || !fs::exists(plugin))
    GTEST_SKIP() << "no Open MPI (libopenmpi-dev, openmpi-bin)";
  write("m.toml", mpi_manifest());
  const auto threads =
      run("batch " + path("m.toml").string() + " --no-plot --threads 2 --out " + path("threads").string() + kMpiJoint);
  ASSERT_EQ(threads.exit_code, 0) << threads.out << threads.err;
  const int status = std::system(
      mpirun_batch(3, path("m.toml").string() + " --no-plot --out " + path("mpi").string() + kMpiJoint, path("mpi.out"))
          .c_str());
  ASSERT_EQ(WEXITSTATUS(status), 0) << test::slurp(path("mpi.out"));
  const std::string log = test::slurp(path("mpi.out"));
  EXPECT_NE(log.find("over 3 MPI ranks (rank 0 hands them out)"), std::string::npos) << log;
  EXPECT_EQ(std::count(log.begin(), log.end(), '['), 5) << log;  // one line per session, from rank 0 only
  EXPECT_EQ(csv_without_wall_times(test::slurp(path("mpi/sessions.csv"))),
            csv_without_wall_times(test::slurp(path("threads/sessions.csv"))));
  for (int k = 0; k < 5; ++k) {
    const std::string id = "s" + std::to_string(k);
    EXPECT_EQ(test::slurp(path("mpi/" + id + "/report.json")), test::slurp(path("threads/" + id + "/report.json")))
        << id;
  }
  // The joint fit: every rank integrated sessions (5 sessions over 3 ranks: 2, 2 and 1 of them).
  const std::string joint = test::slurp(path("threads/joint.json"));
  ASSERT_NE(joint.find("\"lambda\""), std::string::npos) << joint;
  EXPECT_EQ(test::slurp(path("mpi/joint.json")), joint);
  const std::size_t summary = log.find("session integrations over 3 MPI ranks (");
  ASSERT_NE(summary, std::string::npos) << log;
  const std::string per_rank = log.substr(summary, log.find('\n', summary) - summary);
  for (const char* rank : {" on rank 0", " on rank 1", " on rank 2"}) {
    const std::size_t at = per_rank.find(rank);
    ASSERT_NE(at, std::string::npos) << per_rank;
    const std::size_t begin = per_rank.find_last_not_of("0123456789", at - 1) + 1;
    EXPECT_GT(std::stoi(per_rank.substr(begin, at - begin)), 0) << per_rank;
  }

  // Two ranks, on the same sessions (resumed, so only the joint fit runs again).
  fs::copy(path("mpi"), path("mpi2"), fs::copy_options::recursive);
  fs::remove(path("mpi2/joint.json"));
  const int status2 =
      std::system(mpirun_batch(2, path("m.toml").string() + " --no-plot --out " + path("mpi2").string() + kMpiJoint,
                               path("mpi2.out"))
                      .c_str());
  ASSERT_EQ(WEXITSTATUS(status2), 0) << test::slurp(path("mpi2.out"));
  EXPECT_NE(test::slurp(path("mpi2.out")).find("session integrations over 2 MPI ranks ("), std::string::npos)
      << test::slurp(path("mpi2.out"));
  EXPECT_EQ(test::slurp(path("mpi2/joint.json")), joint);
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
