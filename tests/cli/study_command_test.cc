// primer study and primer report, in-process and as the real binary (kill -9, MPI).

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <thread>

#include <gtest/gtest.h>

#include "cli/cli_test_util.h"
#include "study/mpi_transport.h"
#include "study/results_store.h"

extern char** environ;

namespace primer::cli {
namespace {

using test_util::CommandTest;
using test_util::Primer;
using test_util::Read;
namespace fs = std::filesystem;

const std::string kPrimer = std::string(PRIMER_BINARY_DIR) + "/src/cli/primer";
const std::string kTiny = std::string(PRIMER_SOURCE_DIR) + "/tests/study/data/tiny.yaml";

// The records of a study directory by key (the file is in completion order).
std::vector<study::EvaluationRecord> Records(const std::string& dir) {
  std::vector<study::EvaluationRecord> r = study::ReadLog(dir);
  std::sort(r.begin(), r.end(), [](const auto& a, const auto& b) { return a.Key() < b.Key(); });
  return r;
}

// Starts the real binary with extra environment; returns its pid.
pid_t Spawn(const std::vector<std::string>& args, const std::vector<std::string>& env_extra) {
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) env.emplace_back(*e);
  for (const std::string& e : env_extra) env.push_back(e);
  std::vector<char*> argv, envp;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0].c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "posix_spawn " << args[0];
  return pid;
}

// Waits for pid; returns the wait status.
int Wait(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

class StudyCommandTest : public CommandTest {
 protected:
  // An uninterrupted run of the tiny study (one per test binary run would do; it takes < 1 s).
  std::string Reference() {
    const std::string dir = Path("reference");
    const test_util::Result r = Primer({"study", kTiny, "--out", dir});
    EXPECT_EQ(r.code, 0) << r.err;
    return dir;
  }
};

TEST_F(StudyCommandTest, WritesEveryOutputAndTheBestDesignIsAMechanismFile) {
  const std::string dir = Reference();
  for (const char* f : {"evaluations.jsonl", "best.yaml", "best_plant.yaml", "summary.json",
                        "report.html", ".primer-study"}) {
    EXPECT_TRUE(fs::exists(fs::path(dir) / f)) << f;
  }
  EXPECT_TRUE(study::ReadMarker(dir)["complete"].get<bool>());
  const nlohmann::json summary = nlohmann::json::parse(Read(fs::path(dir) / "summary.json"));
  ASSERT_FALSE(summary["best"].is_null());
  EXPECT_EQ(summary["best"]["design"]["site_names"][0], "L6");
  // The tiny study's space has candidates that cannot close: recorded with reasons.
  int failed = 0;
  for (const study::EvaluationRecord& r : Records(dir)) {
    if (r.status != "ok") {
      ++failed;
      EXPECT_FALSE(r.reason.empty()) << r.task << "/" << r.index;
    }
  }
  EXPECT_GT(failed, 0);
  EXPECT_EQ(summary["counts"]["failed"].get<int>(), failed);
  // best.yaml and best_plant.yaml are accepted by the other commands.
  EXPECT_EQ(Primer({"gait", "--mechanism", dir + "/best.yaml", "--summary", Path("g.json")}).code,
            0);
  const test_util::Result sens = Primer({"sensitivity", "--plant", dir + "/best_plant.yaml",
                                         "--sites", "L6", "--out", Path("sens")});
  EXPECT_EQ(sens.code, 0) << sens.err;
  const test_util::Result sim = Primer({"simulate", "--plant", dir + "/best_plant.yaml",
                                        "--duration", "0.02", "--out", Path("sim")});
  EXPECT_LE(sim.code, 1) << sim.err;
}

TEST_F(StudyCommandTest, ReportIsRebuiltFromTheFilesOnDisk) {
  const std::string dir = Reference();
  const std::string before = Read(fs::path(dir) / "report.html");
  fs::remove(fs::path(dir) / "report.html");
  const test_util::Result r = Primer({"report", dir});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string after = Read(fs::path(dir) / "report.html");
  EXPECT_EQ(after, before);
  EXPECT_NE(after.find("Pareto front"), std::string::npos);
  EXPECT_NE(after.find("</html>"), std::string::npos);
  // The finalists' flights are plotted from the series stored in the records.
  EXPECT_NE(after.find("Closed-loop responses"), std::string::npos);
  EXPECT_NE(after.find("gimbal: bank after the kick"), std::string::npos);
  EXPECT_NE(after.find("gimbal: roll rate after the kick"), std::string::npos);
  EXPECT_EQ(after.find("time series are not stored"), std::string::npos);
  EXPECT_NE(after.find("best (finalist 1): L6"), std::string::npos);
  // The series live in the records only, not again in summary.json.
  EXPECT_EQ(Read(fs::path(dir) / "summary.json").find("\"series\""), std::string::npos);
  // The tiny study validates with the PD: the report says what that does not show.
  EXPECT_NE(after.find("PD baseline, which stops the roll rate but neither restores the bank"),
            std::string::npos);
  EXPECT_EQ(Primer({"report", Path("nothing-here")}).code, kExitBadInput);
}

TEST_F(StudyCommandTest, TwoJobsGiveTheRecordsOfOne) {
  const std::string one = Reference();
  const std::string two = Path("two");
  ASSERT_EQ(Primer({"study", kTiny, "--out", two, "--jobs", "2"}).code, 0);
  EXPECT_EQ(Records(two), Records(one));
  EXPECT_EQ(Read(fs::path(two) / "best.yaml"), Read(fs::path(one) / "best.yaml"));
}

// A real SIGKILL in the middle of writing a record (the store's test hook raises it after
// writing half the line), then --resume: the same records and best design as an uninterrupted
// run, nothing repeated (keys are unique in the log) and nothing lost.
TEST_F(StudyCommandTest, ResumeAfterKillNineMidWriteEqualsAnUninterruptedRun) {
  const std::string reference = Reference();
  // Record 9 is the finalist's validation, the long line that carries its flight's series: a
  // kill mid-way through it must not leave a half series behind either.
  const std::vector<study::EvaluationRecord> in_order = study::ReadLog(reference);
  ASSERT_GE(in_order.size(), 9u);
  EXPECT_EQ(in_order[8].kind, study::RecordKind::kValidation);
  EXPECT_TRUE(in_order[8].result["scenarios"][0].contains("series"));
  for (const char* at : {"1", "4", "9"}) {
    const std::string dir = Path(std::string("killed") + at);
    const pid_t pid = Spawn({kPrimer, "study", kTiny, "--out", dir},
                            {std::string("PRIMER_TEST_KILL_AT_RECORD=") + at});
    const int status = Wait(pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "record " << at;
    const std::string log = Read(fs::path(dir) / "evaluations.jsonl");
    ASSERT_FALSE(log.empty());
    EXPECT_NE(log.back(), '\n') << "the kill should leave a torn last line";
    // Without --resume the unfinished study is refused.
    const test_util::Result fresh = Primer({"study", kTiny, "--out", dir});
    EXPECT_EQ(fresh.code, kExitBadInput);
    EXPECT_NE(fresh.err.find("--resume"), std::string::npos) << fresh.err;
    const test_util::Result resumed = Primer({"study", kTiny, "--out", dir, "--resume"});
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_NE(resumed.err.find("torn"), std::string::npos) << resumed.err;
    EXPECT_EQ(Records(dir), Records(reference)) << "killed at record " << at;
    EXPECT_EQ(Read(fs::path(dir) / "best.yaml"), Read(fs::path(reference) / "best.yaml"));
  }
}

// kill -9 from outside, at whatever point the study has reached once a few records are on
// disk, then --resume.
TEST_F(StudyCommandTest, ResumeAfterExternalKillNineEqualsAnUninterruptedRun) {
  const std::string reference = Reference();
  const std::string dir = Path("killed");
  const pid_t pid = Spawn({kPrimer, "study", kTiny, "--out", dir}, {});
  const fs::path log = fs::path(dir) / "evaluations.jsonl";
  for (int i = 0; i < 20000; ++i) {
    std::error_code ec;
    if (fs::exists(log, ec) && fs::file_size(log, ec) > 0) break;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  ::kill(pid, SIGKILL);
  const int status = Wait(pid);
  const test_util::Result resumed = Primer({"study", kTiny, "--out", dir, "--resume"});
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_EQ(Records(dir), Records(reference))
      << (WIFSIGNALED(status) ? "killed" : "finished before the kill");
}

TEST_F(StudyCommandTest, BadStudyFilesExitTwoWithFileLineAndKey) {
  const std::string bad = Write("bad.yaml", "name: x\ndesign_space:\n  candidate_sites: [L6]\n"
                                            "  sites_per_wing: 1\n  mirored: true\n");
  const test_util::Result r = Primer({"study", bad, "--out", Path("o")});
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_NE(r.err.find("bad.yaml:5"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("design_space.mirored"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(Path("o")));  // refused before any work
  const std::string site = Write("site.yaml", "name: x\ndesign_space:\n  candidate_sites: [L99]\n");
  const test_util::Result s = Primer({"study", site, "--out", Path("o")});
  EXPECT_EQ(s.code, kExitBadInput);
  EXPECT_NE(s.err.find("L99"), std::string::npos) << s.err;
  EXPECT_EQ(Primer({"study", Path("missing.yaml")}).code, kExitBadInput);
  EXPECT_EQ(Primer({"study", kTiny, "--jobs", "0", "--out", Path("o")}).code, kExitBadInput);
  EXPECT_EQ(Primer({"study", kTiny, "--bogus"}).code, kExitBadInput);
}

TEST_F(StudyCommandTest, HelpListsTheSchema) {
  const test_util::Result r = Primer({"study", "--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* key : {"design_space.candidate_sites", "optimizer.algorithm",
                          "validation.top_k", "--resume", "--jobs"}) {
    EXPECT_NE(r.out.find(key), std::string::npos) << key;
  }
}

// Two MPI ranks on loopback give the records of one process (a build with MPI and mpirun on
// PATH; CI has both, scripts/setup.sh installs them).
TEST_F(StudyCommandTest, TwoMpiRanksGiveTheRecordsOfOneProcess) {
  if (!study::HaveMpi() || std::system("command -v mpirun >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "built without MPI or no mpirun";
  }
  const std::string one = Reference();
  const std::string two = Path("mpi");
  // Leak checking off under ASan: Open MPI keeps its allocations until exit.
  const std::string command = "mpirun --oversubscribe --allow-run-as-root -x ASAN_OPTIONS=detect_leaks=0 -np 2 " + kPrimer +
                              " study " + kTiny + " --out " + two + " > " + Path("mpi.log") +
                              " 2>&1";
  const int rc = std::system(command.c_str());
  ASSERT_EQ(rc, 0) << Read(Path("mpi.log"));
  EXPECT_EQ(Records(two), Records(one));
  const nlohmann::json summary = nlohmann::json::parse(Read(fs::path(two) / "summary.json"));
  EXPECT_EQ(summary["ranks"], 2);
  EXPECT_EQ(Read(fs::path(two) / "best.yaml"), Read(fs::path(one) / "best.yaml"));
}

}  // namespace
}  // namespace primer::cli
