// The real `primer` binary as a user runs it: exit codes and messages, outputs that are never
// special files or inputs, and run directories that stay whole when a run is killed (SIGKILL
// at every write phase, through PRIMER_TEST_KILL_AT, see common/output.cc) or when runs
// race into one --out. The in-process tests (cli_*_command_test) cover the options in detail.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cli/cli_test_util.h"

extern char** environ;

namespace primer::cli {
namespace {

namespace fs = std::filesystem;
using test_util::Read;

const std::string kPrimer = std::string(PRIMER_BINARY_DIR) + "/src/cli/primer";

struct Process {
  pid_t pid = -1;
  std::string out_path, err_path;
};

struct Outcome {
  int code = -1;   // exit code, or -1 if killed
  int signal = 0;  // the signal that ended it, or 0
  std::string out, err;
};

// Starts `primer args...` with `env` added to the environment, stdout/stderr into files
// named after `tag` in `dir`.
Process Start(const fs::path& dir, const std::string& tag, const std::vector<std::string>& args,
              const std::vector<std::string>& env = {}) {
  Process p;
  p.out_path = (dir / (tag + ".stdout")).string();
  p.err_path = (dir / (tag + ".stderr")).string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, p.out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_addopen(&actions, 2, p.err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  std::vector<std::string> all = {kPrimer};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_strings(env);
  std::vector<char*> envp;
  for (char** e = environ; *e != nullptr; ++e) envp.push_back(*e);
  for (std::string& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  const int rc = posix_spawn(&p.pid, kPrimer.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "cannot start " << kPrimer;
  return p;
}

Outcome Wait(const Process& p) {
  Outcome o;
  int status = 0;
  if (p.pid > 0 && ::waitpid(p.pid, &status, 0) == p.pid) {
    if (WIFEXITED(status)) o.code = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) o.signal = WTERMSIG(status);
  }
  o.out = Read(p.out_path);
  o.err = Read(p.err_path);
  return o;
}

class PrimerBinary : public test_util::CommandTest {
 protected:
  Outcome Run(const std::vector<std::string>& args, const std::vector<std::string>& env = {}) {
    return Wait(Start(dir_, "run" + std::to_string(runs_++), args, env));
  }
  // Entries of `dir` other than the captured stdout/stderr files.
  std::vector<std::string> Entries(const fs::path& dir) const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string n = e.path().filename().string();
      if (n.find(".stdout") == std::string::npos && n.find(".stderr") == std::string::npos) {
        names.push_back(n);
      }
    }
    std::sort(names.begin(), names.end());
    return names;
  }
  // Checks that `run` is a whole simulate run directory and returns its duration_s.
  double WholeSimulateRun(const fs::path& run) {
    EXPECT_EQ(Entries(run), (std::vector<std::string>{".primer-run", "report.html", "summary.json",
                                                      "trajectory.csv"}));
    const nlohmann::json s = nlohmann::json::parse(Read(run / "summary.json"), nullptr, false);
    EXPECT_FALSE(s.is_discarded()) << "summary.json does not parse";
    const std::string html = Read(run / "report.html");
    EXPECT_NE(html.find("</html>"), std::string::npos) << "report.html is cut short";
    const std::string csv = Read(run / "trajectory.csv");
    EXPECT_FALSE(csv.empty());
    EXPECT_EQ(csv.back(), '\n') << "trajectory.csv is cut short";
    return s.is_discarded() ? -1.0 : s.value("duration_s", -1.0);
  }
  int runs_ = 0;
};

std::vector<std::string> Simulate(const std::string& out, const char* duration) {
  return {"simulate", "--duration", duration, "--gnuplot", "none", "--out", out};
}

TEST_F(PrimerBinary, VersionHelpAndExitCodes) {
  Outcome o = Run({"--version"});
  EXPECT_EQ(o.code, 0);
  EXPECT_EQ(o.out, std::string("primer ") + PRIMER_VERSION + "\n");
  o = Run({});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("usage: primer"), std::string::npos);
  o = Run({"gait", "--help"});
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("--samples"), std::string::npos);
  // No option guessing: an abbreviation is an unknown option in every command.
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"gait", "--samp", "10"},
        std::vector<std::string>{"simulate", "--dur", "0.1"},
        std::vector<std::string>{"sensitivity", "--samp", "32", "--out", Path("s")}}) {
    o = Run(args);
    EXPECT_EQ(o.code, 2) << args[1];
    EXPECT_NE(o.err.find("unrecognised option '" + args[1] + "'"), std::string::npos) << o.err;
  }
  o = Run({"gait", "--out"});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("the required argument for option '--out' is missing"), std::string::npos)
      << o.err;
}

TEST_F(PrimerBinary, SpecialFilesAsOutputsAreRefusedAndLeftAlone) {
  ASSERT_EQ(::mkfifo(Path("fifo").c_str(), 0600), 0);
  Outcome o = Run({"gait", "--out", Path("fifo")});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("is a FIFO"), std::string::npos) << o.err;
  EXPECT_TRUE(fs::is_fifo(Path("fifo")));
  o = Run({"gait", "--summary", "/dev/null"});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("--summary '/dev/null': it exists and is a character device"),
            std::string::npos)
      << o.err;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_EQ(o.out, "");  // refused before the work: no gait printed
  o = Run({"simulate", "--duration", "0.01", "--out", Path("fifo")});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("not a directory"), std::string::npos) << o.err;
}

TEST_F(PrimerBinary, AnOutputIsNeverAnInputOrAnotherOutput) {
  const std::string mechanism =
      Read(std::string(PRIMER_SOURCE_DIR) + "/studies/mechanisms/aerobat.yaml");
  const std::string m = Write("m.yaml", mechanism);
  Outcome o = Run({"gait", "--mechanism", m, "--out", m});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("is the same file as the input"), std::string::npos) << o.err;
  EXPECT_EQ(Read(m), mechanism);
  o = Run({"gait", "--out", Path("g.csv"), "--summary", Path("./g.csv")});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("is the same file as --summary"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(Path("g.csv")));
  // A plant file inside simulate's --out.
  fs::create_directories(Path("o"));
  const std::string plant = Read(std::string(PRIMER_SOURCE_DIR) + "/studies/plants/aerobat.yaml");
  Write("o/summary.json", plant);
  o = Run(
      {"simulate", "--plant", Path("o/summary.json"), "--duration", "0.01", "--out", Path("o")});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("holds the input"), std::string::npos) << o.err;
  EXPECT_EQ(Read(Path("o/summary.json")), plant);
}

TEST_F(PrimerBinary, AnEmptyOutputPathIsAnError) {
  for (const std::vector<std::string>& args : {std::vector<std::string>{"gait", "--out", ""},
                                               {"gait", "--summary", ""},
                                               {"simulate", "--duration", "0.01", "--out", ""},
                                               {"sensitivity", "--out", ""}}) {
    const Outcome o = Run(args);
    EXPECT_EQ(o.code, 2) << args[0] << o.err;
    const std::string& option = args[args.size() - 2];
    EXPECT_NE(o.err.find("error: " + option), std::string::npos) << o.err;
    EXPECT_TRUE(o.err.find("is empty") != std::string::npos ||
                o.err.find("is required") != std::string::npos)
        << o.err;
  }
}

TEST_F(PrimerBinary, OutputsAreCheckedBeforeTheWork) {
  const Outcome o = Run(
      {"sensitivity", "--samples", "16", "--no-robustness", "--out", "/proc/primer_cannot/s"});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("/proc/primer_cannot"), std::string::npos) << o.err;
  EXPECT_EQ(o.out, "");  // no ranking printed: nothing was computed
}

TEST_F(PrimerBinary, SimulateKilledAtEveryWritePhaseLeavesTheRunDirectoryWhole) {
  const std::string out = Path("o");
  ASSERT_EQ(Run(Simulate(out, "0.02")).code, 0);
  ASSERT_DOUBLE_EQ(WholeSimulateRun(out), 0.02);
  for (const char* phase : {"staged", "write:summary.json", "write:trajectory.csv",
                            "write:report.html", "commit", "swapped"}) {
    SCOPED_TRACE(phase);
    const Outcome o = Run(Simulate(out, "0.03"), {std::string("PRIMER_TEST_KILL_AT=") + phase});
    EXPECT_EQ(o.signal, SIGKILL) << o.err;
    // The previous result, whole — or, killed after the swap, the new one, whole.
    const double duration = WholeSimulateRun(out);
    EXPECT_DOUBLE_EQ(duration, std::string(phase) == "swapped" ? 0.03 : 0.02);
    // A normal run afterwards restores 0.02 and removes every leftover of the killed one.
    ASSERT_EQ(Run(Simulate(out, "0.02")).code, 0);
    EXPECT_DOUBLE_EQ(WholeSimulateRun(out), 0.02);
    EXPECT_EQ(Entries(dir_), (std::vector<std::string>{".o.primer-lock", "o"}));
  }
}

TEST_F(PrimerBinary, SensitivityKilledOrFailingLeavesThePreviousResult) {
  const std::string out = Path("s");
  const std::vector<std::string> args = {"sensitivity",       "--samples", "16",
                                         "--no-robustness", "--out",     out};
  ASSERT_EQ(Run(args).code, 0);
  const std::string json = Read(out + "/sensitivity.json");
  ASSERT_FALSE(json.empty());
  Outcome o = Run(args, {"PRIMER_TEST_KILL_AT=write:sensitivity.csv"});
  EXPECT_EQ(o.signal, SIGKILL);
  EXPECT_EQ(Read(out + "/sensitivity.json"), json);
  // A run that fails (no site matches) leaves it too.
  std::vector<std::string> bad = args;
  bad.insert(bad.end(), {"--sites", "L99"});
  o = Run(bad);
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(Read(out + "/sensitivity.json"), json);
  ASSERT_EQ(Run(args).code, 0);
  EXPECT_EQ(Entries(dir_), (std::vector<std::string>{".s.primer-lock", "s"}));
}

TEST_F(PrimerBinary, GaitKilledWhileWritingKeepsTheOldFileAndTheNextRunCleansUp) {
  const std::string g = Path("g.csv");
  ASSERT_EQ(Run({"gait", "--out", g}).code, 0);
  const std::string whole = Read(g);
  const Outcome o =
      Run({"gait", "--samples", "720", "--out", g}, {"PRIMER_TEST_KILL_AT=file:g.csv"});
  EXPECT_EQ(o.signal, SIGKILL);
  EXPECT_EQ(Read(g), whole);
  EXPECT_EQ(Entries(dir_).size(), 2u);  // g.csv and the killed run's temporary
  ASSERT_EQ(Run({"gait", "--out", g}).code, 0);
  EXPECT_EQ(Entries(dir_), std::vector<std::string>{"g.csv"});
}

TEST_F(PrimerBinary, KilledWhilePlottingLeavesNothingInTmp) {
  // A "gnuplot" that never finishes: primer is killed while it waits for it.
  const std::string gnuplot = Write("slow-gnuplot", "#!/bin/sh\nexec sleep 3\n");
  ::chmod(gnuplot.c_str(), 0755);
  fs::create_directories(Path("tmp"));
  const Process p = Start(
      dir_, "slow", {"simulate", "--duration", "0.01", "--gnuplot", gnuplot, "--out", Path("o")},
      {"TMPDIR=" + Path("tmp")});
  // Wait (up to 20 s) for gnuplot's working directory to appear, then kill -9.
  bool plotting = false;
  for (int i = 0; i < 2000 && !plotting; ++i) {
    for (const auto& e : fs::directory_iterator(dir_)) {
      if (e.path().filename().string().find(".o.primer-staging-") != 0) continue;
      for (const auto& f : fs::directory_iterator(e.path())) {
        if (f.path().filename().string().find("primer-plot-") == 0) plotting = true;
      }
    }
    if (!plotting) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(plotting) << "gnuplot's working directory is not in the staging directory";
  ::kill(p.pid, SIGKILL);
  EXPECT_EQ(Wait(p).signal, SIGKILL);
  EXPECT_TRUE(fs::is_empty(Path("tmp")));
  EXPECT_FALSE(fs::exists(Path("o")));
  ASSERT_EQ(Run(Simulate(Path("o"), "0.01")).code, 0);
  EXPECT_EQ(Entries(dir_),
            (std::vector<std::string>{".o.primer-lock", "o", "slow-gnuplot", "tmp"}));
}

TEST_F(PrimerBinary, ConcurrentRunsIntoOneDirectoryNeverMix) {
  const std::string out = Path("o");
  const char* durations[] = {"0.02", "0.03", "0.04", "0.05"};
  for (int round = 0; round < 3; ++round) {
    std::vector<Process> running;
    for (int k = 0; k < 4; ++k) {
      std::string tag = std::to_string(round * 10 + k);  // (GCC 12: no "c" + string here)
      tag.insert(tag.begin(), 'c');
      running.push_back(Start(dir_, tag, Simulate(out, durations[k])));
    }
    std::vector<double> finished;
    std::vector<pid_t> winners;
    for (int k = 0; k < 4; ++k) {
      const Outcome o = Wait(running[k]);
      if (o.code == 0) {
        finished.push_back(std::stod(durations[k]));
        winners.push_back(running[k].pid);
      } else {
        EXPECT_EQ(o.code, 2) << o.err;
        EXPECT_NE(o.err.find("another primer run is writing this directory now"), std::string::npos)
            << o.err;
      }
    }
    ASSERT_FALSE(finished.empty());
    const double duration = WholeSimulateRun(out);
    const auto same = [&](double d) { return std::abs(d - duration) < 1e-9; };
    EXPECT_NE(std::find_if(finished.begin(), finished.end(), same), finished.end()) << duration;
    // The marker names the one run that wrote every file.
    const std::string marker = Read(fs::path(out) / ".primer-run");
    const pid_t writer =
        running[std::distance(std::begin(durations),
                              std::find_if(std::begin(durations), std::end(durations),
                                           [&](const char* d) { return same(std::stod(d)); }))]
            .pid;
    EXPECT_NE(marker.find("pid: " + std::to_string(writer) + "\n"), std::string::npos) << marker;
  }
}

}  // namespace
}  // namespace primer::cli
