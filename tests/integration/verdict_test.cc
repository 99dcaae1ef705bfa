// Trustworthy verdicts, end to end with real processes: a design that no sampled loop flies is
// refused before anything starts; flown anyway, the plant interlock stops it (exit 4) and
// report.json / report.html say so; a run with nothing to measure reports null, not the
// prediction; a long loop delay is reported in bounded time; SIGTERM leaves a report.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::Background;
using dofc::testing::RunDofc;
using nlohmann::json;
using ::testing::AnyOf;
using ::testing::HasSubstr;

// The 30-mass cantilever of the issue, pairs placed by the thesis criterion: Theta_I nearly
// singular, C1 entries of order 1e9, unstable at 200 Hz although Theorem 2.1 holds.
constexpr char kThesisChain[] =
    "name: \"chain30-thesis\"\n"
    "structure {\n"
    "  chain { dof: 30 masses: [1] springs: [100] boundary: FIXED_FREE }\n"
    "  modal_damping: 0.005\n"
    "}\n"
    "pairs { place: 3 criterion: THESIS }\n"
    "design { added_damping: [0.05, 0.04, 0.03] }\n"
    "initial { thesis_step: true }\n"
    "run { rate_hz: 200 duration_s: 2 }\n";

class VerdictTest : public dofc::testing::TestbedFixture {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return Dir(name);
  }
  static std::string Slurp(const fs::path& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  // Every number of trajectory.csv is finite.
  static void ExpectFiniteTrajectory(const fs::path& csv) {
    const auto rows = Csv(csv);
    ASSERT_FALSE(rows.empty());
    for (size_t k = 0; k < rows.size(); ++k) {
      for (double v : rows[k]) ASSERT_TRUE(std::isfinite(v)) << "row " << k;
    }
  }
};

TEST_F(VerdictTest, UnstableSampledLoopIsRefusedBeforeAnyProcessStarts) {
  const std::string scenario = Write("thesis.pbtxt", kThesisChain);
  const auto r = RunDofc({"testbed", "run", scenario, "--out", Dir("run")},
                         std::chrono::seconds(120));
  EXPECT_EQ(r.exit_code, 3) << r;
  EXPECT_THAT(r.err, HasSubstr("sampled loop at 200 Hz"));
  EXPECT_THAT(r.err, HasSubstr("spectral radius"));
  EXPECT_THAT(r.err, HasSubstr("leaves the unit circle"));
  EXPECT_THAT(r.err, HasSubstr("--allow-unstable"));
  EXPECT_FALSE(fs::exists(dir_ / "run" / "plant.log")) << "a node was started";
  EXPECT_FALSE(fs::exists(dir_ / "run" / "nodes.json"));
}

TEST_F(VerdictTest, FlownAnywayTheInterlockStopsItAndTheReportSaysSo) {
  const std::string scenario = Write("thesis.pbtxt", kThesisChain);
  const auto r = RunDofc({"testbed", "run", scenario, "--out", Dir("run"), "--allow-unstable",
                          "--quiet"},
                         std::chrono::seconds(200));
  ASSERT_EQ(r.exit_code, 4) << r;
  const json report = Read(dir_ / "run" / "report.json");
  const json& v = report["verdict"];
  EXPECT_EQ(v["predicted_stable"], false) << v;
  EXPECT_THAT(v["observed"].get<std::string>(), AnyOf("diverged", "interlocked")) << v;
  EXPECT_EQ(v["agrees"], true) << v;
  EXPECT_THAT(v["reason"].get<std::string>(), HasSubstr("interlock"));
  ASSERT_TRUE(v["step"].is_number());
  EXPECT_LT(v["step"].get<int64_t>(), 400);  // stopped long before the end of the run
  EXPECT_GT(report["certificate"]["sampled"]["spectral_radius"].get<double>(), 1.0);
  // Two steps say nothing about damping: null with the reason, not a number.
  for (const auto& m : report["modes"]) {
    EXPECT_TRUE(m["measured_damping_ratio"].is_null()) << m;
    EXPECT_THAT(m["measured_note"].get<std::string>(), HasSubstr("too few steps")) << m;
  }
  ExpectFiniteTrajectory(dir_ / "run" / "trajectory.csv");
  const std::string html = Slurp(dir_ / "run" / "report.html");
  EXPECT_THAT(html, HasSubstr("id=\"verdict\""));
  EXPECT_THAT(html, AnyOf(HasSubstr("DIVERGED"), HasSubstr("INTERLOCKED")));
  // The pairs and the coordinator stopped on the plant's NODE_FAILED.
  ExpectNoneAlive(NodePids(dir_ / "run"));
}

TEST_F(VerdictTest, ForceLimitTripsTheInterlockWhereTheOfflineLoopFirstExceedsIt) {
  const std::string run = "run { rate_hz: 100 duration_s: 2 }\n";
  const std::string free = Write("free.pbtxt", std::string(dofc::testing::kEx21Scenario) + run);
  const std::string limited = Write("limited.pbtxt", std::string(dofc::testing::kEx21Scenario) +
                                                         run + "safety { max_force: 0.01 }\n");
  // Independent: the offline loop without a limit, and its first step with |u| > 0.01 N.
  const auto sim = RunDofc({"simulate", free, "--out", Dir("free.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  const auto offline = Csv(dir_ / "free.csv");
  size_t first = offline.size();
  for (size_t k = 0; k < offline.size() && first == offline.size(); ++k) {
    for (size_t j = offline[k].size() - 2; j < offline[k].size(); ++j) {
      if (std::abs(offline[k][j]) > 0.01) first = k;
    }
  }
  ASSERT_LT(first, offline.size());
  const auto r = RunDofc({"testbed", "run", limited, "--out", Dir("run"), "--quiet"},
                         std::chrono::seconds(200));
  ASSERT_EQ(r.exit_code, 4) << r;
  const json report = Read(dir_ / "run" / "report.json");
  EXPECT_EQ(report["verdict"]["observed"], "interlocked") << report["verdict"];
  EXPECT_EQ(report["verdict"]["step"], first) << report["verdict"];
  EXPECT_THAT(report["verdict"]["reason"].get<std::string>(),
              HasSubstr(fmt::format("beyond safety.max_force = 0.01 N at step {}", first)));
  EXPECT_THAT(r.err, HasSubstr("interlocked"));
  // Up to the trip the run is the offline loop; the trip's row has zero force and is the last.
  const auto t = Csv(dir_ / "run" / "trajectory.csv");
  ASSERT_EQ(t.size(), first + 1);
  for (size_t k = 0; k < first; ++k) {
    for (size_t j = 0; j < t[k].size(); ++j) ASSERT_NEAR(t[k][j], offline[k][j], 1e-12) << k;
  }
  EXPECT_EQ(t[first][t[first].size() - 1], 0.0);
  EXPECT_EQ(t[first][t[first].size() - 2], 0.0);
  ExpectFiniteTrajectory(dir_ / "run" / "trajectory.csv");
  // `dofc simulate` applies the same interlock: exit 4 and the same trajectory.
  const auto lim = RunDofc({"simulate", limited, "--out", Dir("limited.csv")});
  EXPECT_EQ(lim.exit_code, 4) << lim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "limited.csv"), t), 1e-12);
}

TEST_F(VerdictTest, ZeroInitialStateIsMeasuredAsNull) {
  // Ex. 2.1 released from rest: nothing ever moves.
  std::string text = dofc::testing::kEx21Scenario;
  text.replace(text.find("initial { thesis_step: true }"), 29, "initial { modal_displacement: [0] }");
  const std::string scenario = Write("rest.pbtxt", text + "run { rate_hz: 100 duration_s: 2 }\n");
  const auto r = RunDofc({"testbed", "run", scenario, "--out", Dir("run"), "--quiet"},
                         std::chrono::seconds(200));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  ASSERT_EQ(report["modes"].size(), 2u);
  for (const auto& m : report["modes"]) {
    EXPECT_TRUE(m["measured_damping_ratio"].is_null()) << m;
    EXPECT_THAT(m["measured_note"].get<std::string>(), HasSubstr("identically zero")) << m;
    EXPECT_TRUE(m["predicted_damping_ratio"].is_number()) << m;
  }
  EXPECT_EQ(report["verdict"]["observed"], "at_rest");
  EXPECT_TRUE(report["verdict"]["agrees"].is_null());
}

TEST_F(VerdictTest, LongLoopDelayIsReportedInBoundedTime) {
  // The case: 300 ms of command delay at 200 Hz on the 30-DOF chain (conditioning
  // placement): 60 periods of delay. The old report step took 23 minutes here.
  const std::string scenario = Write(
      "delay.pbtxt", "name: \"chain30-delay\"\n"
                     "structure {\n"
                     "  chain { dof: 30 masses: [1] springs: [100] boundary: FIXED_FREE }\n"
                     "  modal_damping: 0.005\n"
                     "}\n"
                     "pairs { place: 3 }\n"
                     "design { added_damping: [0.05, 0.04, 0.03] }\n"
                     "initial { thesis_step: true }\n"
                     "run { rate_hz: 200 duration_s: 5 }\n"
                     "network { rule { to: \"plant\" delay_ms: 300 } max_data_age_ms: 1000 }\n");
  const auto start = std::chrono::steady_clock::now();
  const auto r = RunDofc({"testbed", "run", scenario, "--out", Dir("run"), "--quiet"},
                         std::chrono::seconds(280));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(r.timed_out) << r;
  ASSERT_THAT(r.exit_code, AnyOf(0, 4)) << r;
  const json report = Read(dir_ / "run" / "report.json");
  EXPECT_EQ(report["loop_delay_steps"]["max"], 60);
  EXPECT_EQ(report["certificate"]["sampled"]["delay_steps"], 60);
  ASSERT_EQ(report["modes"].size(), 3u);
  // Generous: the whole run (1000 lockstep steps) and its report; the report step alone is
  // measured in tests/bench (report_bench).
  EXPECT_LT(seconds, 240.0);
}

TEST_F(VerdictTest, SigtermMidRunExits143WithAReport) {
  const std::string scenario = Write(
      "ex21.pbtxt", std::string(dofc::testing::kEx21Scenario) +
                        "run { mode: REALTIME rate_hz: 100 duration_s: 60 }\n");
  Background launcher({"testbed", "run", scenario, "--out", Dir("run"), "--verbose"},
                      Dir("launcher.log"));
  ASSERT_TRUE(WaitForText(dir_ / "run" / "plant.log", "running", std::chrono::seconds(60)))
      << Slurp(dir_ / "launcher.log");
  std::this_thread::sleep_for(std::chrono::seconds(1));  // let it fly a little (100 steps)
  launcher.Signal(SIGTERM);
  const int code = launcher.Wait(std::chrono::seconds(60));
  ASSERT_EQ(code, 143) << Slurp(dir_ / "launcher.log");
  const json report = Read(dir_ / "run" / "report.json");
  EXPECT_EQ(report["verdict"]["observed"], "interrupted") << report["verdict"];
  EXPECT_GT(report["loop"]["steps"].get<int64_t>(), 0);
  EXPECT_LT(report["loop"]["steps"].get<int64_t>(), 6000);
  ExpectNoneAlive(NodePids(dir_ / "run"));
}

}  // namespace
