// `primer trim` end to end (label "slow": two trims of the Aerobat, ~10 s in Release).

#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_test_util.h"

namespace primer::cli {
namespace {

using test_util::CommandTest;
using test_util::Primer;
using test_util::Read;

using TrimCommandTest = CommandTest;

TEST_F(TrimCommandTest, HelpAndBadInput) {
  const auto help = Primer({"trim", "--help"});
  EXPECT_EQ(help.code, kExitSuccess);
  EXPECT_NE(help.out.find("--speed"), std::string::npos);
  EXPECT_NE(help.out.find("trim.yaml"), std::string::npos);
  EXPECT_EQ(Primer({"trim", "--bogus"}).code, kExitBadInput);
  EXPECT_EQ(Primer({"trim", "extra"}).code, kExitBadInput);
  const auto speed = Primer({"trim", "--speed", "-1"});
  EXPECT_EQ(speed.code, kExitBadInput);
  EXPECT_NE(speed.err.find("--speed = -1, must be > 0"), std::string::npos) << speed.err;
  const auto pitch = Primer({"trim", "--guess-pitch", "95"});
  EXPECT_EQ(pitch.code, kExitBadInput);
  EXPECT_NE(pitch.err.find("pitch_deg': must be < 90, got 95"), std::string::npos) << pitch.err;
  // A bad plant file names file, line and field.
  const std::string bad = Write("bad.yaml", "name: x\nmechanism: aerobat\nbody: 3\n");
  const auto file = Primer({"trim", "--plant", bad});
  EXPECT_EQ(file.code, kExitBadInput);
  EXPECT_NE(file.err.find("bad.yaml:3"), std::string::npos) << file.err;
  EXPECT_NE(file.err.find("body"), std::string::npos) << file.err;
  const auto initial = Primer({"simulate", "--initial", "nope"});
  EXPECT_EQ(initial.code, kExitBadInput);
  EXPECT_NE(initial.err.find("--initial = 'nope', must be one of: file, trim"),
            std::string::npos)
      << initial.err;
  EXPECT_EQ(Primer({"simulate", "--initial", "trim", "--pitch", "3"}).code, kExitBadInput);
  // A plant file on a wind-tunnel stand is refused, not trimmed as if it flew free.
  const std::string tunnel =
      Write("tunnel.yaml", Read(std::string(PRIMER_SOURCE_DIR) + "/studies/plants/aerobat.yaml") +
                               "\nstand: {type: wind_tunnel, freestream_mps: 2.08, "
                               "free_rotations: [roll]}\n");
  const auto stand = Primer({"trim", "--plant", tunnel, "--out", Path("tunnel_out")});
  EXPECT_EQ(stand.code, kExitBadInput);
  EXPECT_NE(stand.err.find("must be 'free'"), std::string::npos) << stand.err;
  EXPECT_FALSE(std::filesystem::exists(Path("tunnel_out")));
}

TEST_F(TrimCommandTest, WritesTheOrbitAndAPlantFileSimulateAccepts) {
  const auto r = Primer({"trim", "--plant", "aerobat", "--out", Path("t")});
  ASSERT_EQ(r.code, kExitSuccess) << r.err;
  EXPECT_NE(r.out.find("trim: converged"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Floquet multipliers"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pitch / pitch rate divergence"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(Read(Path("t/trim.json")));
  EXPECT_TRUE(j["usable"].get<bool>());
  EXPECT_LE(j["orbit_residual"].get<double>(), 1e-8);
  EXPECT_LT(j["orbit"]["flight_path_deg"].get<double>(), 0.0);
  EXPECT_EQ(j["orbit"]["section"]["aero_state"].size(), 48u);
  EXPECT_EQ(j["floquet"]["multipliers"].size(), 49u);
  EXPECT_GT(j["floquet"]["multipliers"][0]["magnitude"].get<double>(), 1.0);
  EXPECT_FALSE(j["floquet"]["multipliers"][0]["name"].get<std::string>().empty());
  const std::string html = Read(Path("t/report.html"));
  EXPECT_NE(html.find("Floquet multipliers"), std::string::npos);
  EXPECT_NE(html.find("pitch / pitch rate divergence"), std::string::npos);
  // The trimmed plant file flies the orbit: one period later the state is back, so the
  // pitch oscillation over the last cycle is the orbit's and nothing tumbles.
  ASSERT_TRUE(std::filesystem::exists(Path("t/trim.yaml")));
  const auto sim = Primer({"simulate", "--plant", Path("t/trim.yaml"), "--duration", "0.3",
                           "--out", Path("s")});
  ASSERT_EQ(sim.code, kExitSuccess) << sim.err;
  const nlohmann::json s = nlohmann::json::parse(Read(Path("s/summary.json")));
  EXPECT_NEAR(s["pitch_oscillation_amplitude_deg"].get<double>(),
              j["orbit"]["pitch_oscillation_deg"].get<double>(), 1e-3);
  EXPECT_NEAR(s["mean_lift_over_weight"].get<double>(), 1.0, 1e-3);
}

TEST_F(TrimCommandTest, AFixedSpeedWithoutAnOrbitSaysSoAndExitsOne) {
  // The finding: at the reference 2.08 m/s the bounded aerodynamics cannot carry the
  // weight at any pitch, so there is no orbit at that speed.
  // One guess and 10 iterations per solve keep it short; the least residual stays far above
  // any orbit's.
  std::filesystem::create_directories(Path("t"));
  Write("t/trim.yaml", "stale");  // from an earlier run: must not survive a failed one
  const auto r = Primer({"trim", "--speed", "2.08", "--guess-pitch", "10", "--guess-flight-path",
                         "-30", "--max-iterations", "10", "--out", Path("t")});
  EXPECT_EQ(r.code, kExitFailedRun) << r.out;
  EXPECT_NE(r.err.find("no periodic orbit"), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(Read(Path("t/trim.json")));
  EXPECT_FALSE(j["usable"].get<bool>());
  EXPECT_GT(j["shooting"]["final_max_residual"].get<double>(), 1e-3);
  EXPECT_FALSE(std::filesystem::exists(Path("t/trim.yaml")));
}

}  // namespace
}  // namespace primer::cli
