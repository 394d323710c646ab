// The output layer (common/output.h): special files and inputs are never overwritten, a run
// directory is replaced whole or not at all, leftovers of killed runs are cleaned up.
#include "common/output.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "common/error.h"

namespace primer {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The message of the primer::Error `f` throws, or "" (and a test failure) if it does not.
template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no primer::Error thrown";
  return "";
}

// The pid of a process that has exited (and been reaped): no process has it now.
long DeadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

class OutputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "primer_output_test_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr) << std::strerror(errno);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Make(const std::string& name, const std::string& text) const {
    fs::create_directories((dir_ / name).parent_path());
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  fs::path dir_;
};

TEST_F(OutputTest, WritesAndReplacesWholeFilesLeavingNoTemporary) {
  const std::string file = Path("a/b.txt");
  WriteFileAtomically(file, "first");
  EXPECT_EQ(Slurp(file), "first");
  WriteFileAtomically(file, "second, longer");
  EXPECT_EQ(Slurp(file), "second, longer");
  EXPECT_EQ(Entries(dir_ / "a"), std::vector<std::string>{"b.txt"});
}

TEST_F(OutputTest, RefusesAFifoADirectoryAndADeviceNamingThem) {
  ASSERT_EQ(::mkfifo(Path("fifo").c_str(), 0600), 0);
  std::string e = ErrorOf([&] { WriteFileAtomically(Path("fifo"), "x"); });
  EXPECT_NE(e.find("is a FIFO (named pipe); primer writes only regular files"), std::string::npos)
      << e;
  EXPECT_TRUE(fs::is_fifo(Path("fifo")));  // still a FIFO, not replaced

  fs::create_directories(Path("d"));
  e = ErrorOf([&] { CheckOutputFile(Path("d"), "--out"); });
  EXPECT_NE(e.find("--out '" + Path("d") + "': it exists and is a directory"), std::string::npos)
      << e;

  // A private character device with /dev/null's numbers (mknod needs root).
  if (::mknod(Path("null").c_str(), S_IFCHR | 0600, makedev(1, 3)) == 0) {
    e = ErrorOf([&] { WriteFileAtomically(Path("null"), "x"); });
    EXPECT_NE(e.find("is a character device"), std::string::npos) << e;
    EXPECT_TRUE(fs::is_character_file(Path("null")));
  } else {
    EXPECT_EQ(errno, EPERM) << std::strerror(errno);
  }
  // Nothing was left beside them.
  for (const std::string& name : Entries(dir_))
    EXPECT_EQ(name.find("primer-tmp"), std::string::npos);
}

TEST_F(OutputTest, ASymlinkIsResolvedAndItsRealFileWritten) {
  Make("real.txt", "old");
  fs::create_symlink(Path("real.txt"), Path("link.txt"));
  WriteFileAtomically(Path("link.txt"), "new");
  EXPECT_TRUE(fs::is_symlink(Path("link.txt")));
  EXPECT_EQ(Slurp(Path("real.txt")), "new");
  // A symlink to a FIFO is a FIFO; a dangling one is refused.
  ASSERT_EQ(::mkfifo(Path("fifo").c_str(), 0600), 0);
  fs::create_symlink(Path("fifo"), Path("to_fifo"));
  EXPECT_NE(ErrorOf([&] { WriteFileAtomically(Path("to_fifo"), "x"); }).find("FIFO"),
            std::string::npos);
  fs::create_symlink(Path("missing/x"), Path("dangling"));
  EXPECT_NE(
      ErrorOf([&] { WriteFileAtomically(Path("dangling"), "x"); }).find("symlink to a missing"),
      std::string::npos);
  EXPECT_TRUE(fs::is_symlink(Path("dangling")));
}

TEST_F(OutputTest, UnwritablePlaceIsAnErrorNamingIt) {
  const std::string e = ErrorOf([] { WriteFileAtomically("/proc/primer_cannot/x.txt", "x"); });
  EXPECT_NE(e.find("/proc/primer_cannot"), std::string::npos) << e;
}

TEST_F(OutputTest, StaleTemporariesOfDeadProcessesAreRemovedLiveOnesKept) {
  const std::string dead = ".g.csv.primer-tmp-" + std::to_string(DeadPid()) + "-abcdef";
  const std::string live = ".g.csv.primer-tmp-" + std::to_string(::getpid()) + "-abcdef";
  Make(dead, "truncated");
  Make(live, "being written");
  Make(".other.csv.primer-tmp-" + std::to_string(DeadPid()) + "-abcdef", "another target's");
  WriteFileAtomically(Path("g.csv"), "whole");
  EXPECT_FALSE(fs::exists(Path(dead)));
  EXPECT_TRUE(fs::exists(Path(live)));
  EXPECT_EQ(Entries(dir_).size(), 3u);  // g.csv, the live one, the other target's
}

TEST_F(OutputTest, PlanRefusesAnOutputThatIsAnInputByInodeNotName) {
  const std::string input = Make("m.yaml", "mechanism");
  fs::create_hard_link(input, Path("alias.yaml"));
  OutputPlan plan;
  plan.AddInput(input);
  plan.AddInput("aerobat");  // a built-in name: ignored
  std::string e = ErrorOf([&] { plan.AddOutputFile(Path("alias.yaml"), "--out"); });
  EXPECT_NE(e.find("is the same file as the input '" + input + "'"), std::string::npos) << e;
  e = ErrorOf([&] { plan.AddOutputFile(Path("./m.yaml"), "--summary"); });
  EXPECT_NE(e.find("--summary"), std::string::npos) << e;
  EXPECT_EQ(Slurp(input), "mechanism");
}

TEST_F(OutputTest, PlanRefusesTwoOutputsOnOneFileAndOutputsInsideAnOutputDirectory) {
  OutputPlan plan;
  plan.AddOutputFile(Path("g.csv"), "--out");
  std::string e = ErrorOf([&] { plan.AddOutputFile(Path("sub/../g.csv"), "--summary"); });
  EXPECT_NE(e.find("--summary '" + Path("sub/../g.csv") + "' is the same file as --out"),
            std::string::npos)
      << e;
  plan.AddOutputDirectory(Path("run"), "--out-dir");
  e = ErrorOf([&] { plan.AddOutputFile(Path("run/x.csv"), "--table"); });
  EXPECT_NE(e.find("lies inside the output directory --out-dir"), std::string::npos) << e;
  e = ErrorOf([&] { plan.AddOutputDirectory(dir_.string(), "--other"); });
  EXPECT_NE(e.find("overlaps the output"), std::string::npos) << e;
}

TEST_F(OutputTest, PlanRefusesAnOutputDirectoryHoldingAnInput) {
  const std::string input = Make("run/plant.yaml", "plant");
  OutputPlan plan;
  plan.AddInput(input);
  const std::string e = ErrorOf([&] { plan.AddOutputDirectory(Path("run"), "--out"); });
  EXPECT_NE(e.find("holds the input '" + input + "'"), std::string::npos) << e;
  // Also a hard link of an input that sits elsewhere.
  const std::string outside = Make("plant2.yaml", "plant");
  fs::create_directories(Path("run2"));
  fs::create_hard_link(outside, Path("run2/summary.json"));
  OutputPlan plan2;
  plan2.AddInput(outside);
  EXPECT_NE(ErrorOf([&] {
              plan2.AddOutputDirectory(Path("run2"), "--out");
            }).find("the same file as the input"),
            std::string::npos);
}

TEST_F(OutputTest, RunDirectoryAppearsWholeAndReplacesThePreviousRunWhole) {
  {
    RunDirectory run(Path("out"), "test", {"a.txt", "b.txt"});
    run.Write("a.txt", "run 1 a");
    run.Write("b.txt", "run 1 b");
    EXPECT_FALSE(fs::exists(Path("out")));  // nothing visible before Commit
    run.Commit();
  }
  EXPECT_EQ(Slurp(Path("out/a.txt")), "run 1 a");
  EXPECT_NE(Slurp(Path("out/.primer-run")).find("files:\na.txt\nb.txt\n"), std::string::npos);
  {
    RunDirectory run(Path("out"), "test", {"a.txt", "b.txt"});
    run.Write("a.txt", "run 2 a");  // run 2 writes no b.txt: none may remain from run 1
    run.Commit();
  }
  EXPECT_EQ(Entries(Path("out")), (std::vector<std::string>{".primer-run", "a.txt"}));
  EXPECT_EQ(Slurp(Path("out/a.txt")), "run 2 a");
  // Beside it only the lock file: no staging or swapped-out copies.
  EXPECT_EQ(Entries(dir_), (std::vector<std::string>{".out.primer-lock", "out"}));
}

TEST_F(OutputTest, RunDirectoryNotCommittedLeavesThePreviousResultUntouched) {
  {
    RunDirectory run(Path("out"), "test", {"a.txt"});
    run.Write("a.txt", "complete");
    run.Commit();
  }
  {
    RunDirectory run(Path("out"), "test", {"a.txt"});
    run.Write("a.txt", "half");
    // destroyed without Commit(): an error in the middle of a run
  }
  EXPECT_EQ(Slurp(Path("out/a.txt")), "complete");
  EXPECT_EQ(Entries(dir_), (std::vector<std::string>{".out.primer-lock", "out"}));
}

TEST_F(OutputTest, ASecondRunIntoTheSameDirectoryFailsWhileTheFirstHoldsIt) {
  RunDirectory first(Path("out"), "test", {"a.txt"});
  const std::string e = ErrorOf([&] { RunDirectory second(Path("out"), "test", {"a.txt"}); });
  EXPECT_NE(e.find("another primer run is writing this directory now"), std::string::npos) << e;
  first.Write("a.txt", "first");
  first.Commit();
  EXPECT_EQ(Slurp(Path("out/a.txt")), "first");
}

TEST_F(OutputTest, RunDirectoryNeverReplacesADirectoryOfOtherFiles) {
  Make("home/notes.txt", "precious");
  const std::string e = ErrorOf([&] { RunDirectory run(Path("home"), "simulate", {"a.txt"}); });
  EXPECT_NE(e.find("holds 'notes.txt', which primer simulate did not write"), std::string::npos)
      << e;
  EXPECT_EQ(Slurp(Path("home/notes.txt")), "precious");
  // The refusal released the lock: once the user's file is gone, a run in the same process
  // can write the directory (a lock leaked by the throwing constructor made it "another run").
  fs::remove(Path("home/notes.txt"));
  {
    RunDirectory run(Path("home"), "simulate", {"a.txt"});
    run.Write("a.txt", "new");
    run.Commit();
  }
  EXPECT_EQ(Slurp(Path("home/a.txt")), "new");
  // A file where the directory should be, and the root, are refused too.
  Make("file", "x");
  EXPECT_NE(ErrorOf([&] { RunDirectory run(Path("file"), "t", {}); }).find("not a directory"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { RunDirectory run("/", "t", {}); }).find("/"), std::string::npos);
}

TEST_F(OutputTest, LeftoversOfAKilledRunAreRemovedByTheNextRun) {
  Make(".out.primer-staging-" + std::to_string(DeadPid()) + "-abcdef/a.txt", "killed run");
  Make(".out.primer-staging-123-zzzzzz/plot/x.svg", "killed while plotting");
  {
    RunDirectory run(Path("out"), "test", {"a.txt"});
    run.Write("a.txt", "new");
    run.Commit();
  }
  EXPECT_EQ(Entries(dir_), (std::vector<std::string>{".out.primer-lock", "out"}));
}

TEST_F(OutputTest, ATargetMovedAsideByAKilledNonAtomicSwapIsPutBack) {
  Make(".out.primer-old-" + std::to_string(DeadPid()) + "-0/a.txt", "previous complete");
  {
    RunDirectory run(Path("out"), "test", {"a.txt"});
    EXPECT_EQ(Slurp(Path("out/a.txt")), "previous complete");  // restored before the run
  }
  EXPECT_EQ(Slurp(Path("out/a.txt")), "previous complete");
}

}  // namespace
}  // namespace primer
