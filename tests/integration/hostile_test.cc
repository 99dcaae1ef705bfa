// A hostile participant on a plain run (issue 14): one sample per row of the table,
// written by dofc_intruder (intruder_main.cc) at the plant's step 200 on the run's own domain
// and partition. Every node validates every sample, so a lockstep run must stay bit-identical
// to `dofc simulate`, exit 0, and count the refusal under the right topic and reason in
// report.json network.refused, and nowhere else. Plus: the launcher fails when a node dies
// without a crash rule planning it.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::Background;
using dofc::testing::RunDofc;
using nlohmann::json;
using ::testing::HasSubstr;

struct Attack {
  const char* name;               // test name suffix
  std::vector<std::string> args;  // dofc_intruder flags after --domain/--partition
  const char* topic;              // where the refusal is counted
  const char* reason;
  int count;    // how many nodes refuse the one sample
  int readers;  // readers of the topic the intruder's writer matches before it writes
};

std::ostream& operator<<(std::ostream& os, const Attack& a) { return os << a.name; }

class HostileTest : public dofc::testing::TestbedFixture {
 protected:
  std::string Scenario(const std::string& run) {
    const fs::path p = dir_ / "scenario.pbtxt";
    std::ofstream(p) << dofc::testing::kEx21Scenario << run << "\nrecording { disabled: true }\n";
    return p.string();
  }
  static std::string Text(const fs::path& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  // The run's key the launcher wrote to `out`/run.key (at most 10 s after run.json); "" if none.
  static std::string RunKey(const fs::path& out) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < end) {
      std::string key;
      std::ifstream(out / "run.key") >> key;
      if (key.size() == 32) return key;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "no run.key in " << out;
    return "";
  }
  // Runs the scenario with an intruder writing `attack` at step 200, once its writer matched
  // `readers` readers (0: at once); returns report.json. `insider`: the intruder carries the
  // run's key (a node of the run gone wrong, or someone who captured the key from discovery),
  // so the nodes judge its samples by their content; else they refuse it as foreign_writer.
  json RunWith(const std::string& scenario, const std::vector<std::string>& attack,
               int expected_exit = 0, int readers = 0, bool insider = true,
               const char* verbosity = "-q") {
    Background run({"testbed", "run", scenario, "--out", Dir("run"), verbosity}, Dir("run.log"));
    const json info = WaitForRun(dir_ / "run");
    if (!info.is_object()) return json();
    std::vector<std::string> args = {"--domain",    std::to_string(info["domain"].get<int>()),
                                     "--partition", info["partition"].get<std::string>(),
                                     "--at-step",   "200",
                                     "--readers",   std::to_string(readers),
                                     "--timeout",   "60"};
    if (insider) args.insert(args.end(), {"--run-key", RunKey(dir_ / "run")});
    args.insert(args.end(), attack.begin(), attack.end());
    Background intruder(DOFC_INTRUDER, args, Dir("intruder.log"));
    EXPECT_EQ(run.Wait(std::chrono::seconds(120)), expected_exit) << Text(Dir("run.log"));
    EXPECT_EQ(intruder.Wait(std::chrono::seconds(30)), 0) << Text(Dir("intruder.log"));
    EXPECT_THAT(Text(Dir("intruder.log")), ::testing::ContainsRegex("wrote dofc/|flooded dofc/"));
    if (!fs::exists(dir_ / "run" / "report.json")) return json();
    return Read(dir_ / "run" / "report.json");
  }
};

class HostileRow : public HostileTest, public ::testing::WithParamInterface<Attack> {};

TEST_P(HostileRow, LockstepRunIsTheOfflineLoopAndTheRefusalIsCounted) {
  const Attack& a = GetParam();
  // 10000 lockstep steps (a few seconds of wall time): long enough for the intruder, started
  // with the run, to be discovered and write its sample at the first step >= 200 it sees.
  const std::string sc = Scenario("run { mode: LOCKSTEP rate_hz: 100 duration_s: 100 }");
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  const json report = RunWith(sc, a.args, 0, a.readers);
  ASSERT_TRUE(report.is_object());
  // Bit-identical states and forces; the time column is k / rate offline and k * period live.
  auto a_rows = Csv(dir_ / "run" / "trajectory.csv"), b_rows = Csv(Dir("sim.csv"));
  EXPECT_LT(MaxDifference(a_rows, b_rows), 1e-12);
  for (auto* rows : {&a_rows, &b_rows}) {
    for (auto& row : *rows) row[1] = 0.0;
  }
  EXPECT_EQ(MaxDifference(a_rows, b_rows), 0.0);
  // Exactly this refusal, by as many nodes as read the topic, and nothing else.
  const json expected = {{a.topic, {{a.reason, a.count}}}};
  EXPECT_EQ(report["network"]["refused"], expected) << report["network"].dump(2);
  int by_writer = 0;
  for (const auto& w : report["network"]["refused_writers"]) {
    EXPECT_EQ(w["topic"], a.topic);
    EXPECT_EQ(w["reason"], a.reason);
    EXPECT_FALSE(w["writer"].get<std::string>().empty());
    by_writer += w["count"].get<int>();
  }
  EXPECT_EQ(by_writer, a.count);
  EXPECT_NE(Text(dir_ / "run" / "report.html").find(a.reason), std::string::npos)
      << "report.html names the reason";
}

// `readers`: every reader the intruder's writer matches in such a run, counting or not (a
// sensor sample also reaches the other station's pair and the intruder's own sensor reader, a
// status also the launcher's watcher). The intruder waits for all of them, so that none misses the
// one sample for want of discovery (seen as 2 of 3 refusals of the status on a loaded machine).
const Attack kRows[] = {
    {"CommandForceNan",
     {"--topic", "command", "--field", "force", "--value", "nan"},
     "dofc/command",
     "not_finite",
     1,
     1},
    {"CommandForce1e300",
     {"--topic", "command", "--field", "force", "--value", "1e300"},
     "dofc/command",
     "force_out_of_range",
     1,
     1},
    {"CommandStep1e18",
     {"--topic", "command", "--field", "step", "--value", "1e18"},
     "dofc/command",
     "step_out_of_window",
     1,
     1},
    {"CommandForStation999",
     {"--topic", "command", "--station", "999"},
     "dofc/command",
     "unknown_station",
     1,
     1},
    {"CommandFromASecondWriter", {"--topic", "command"}, "dofc/command", "second_writer", 1, 1},
    // Station 9's measurements reach only the pair that listens to it, sa-2 (sa-9 does not
    // subscribe to its own station).
    {"MeasurementNan",
     {"--topic", "measurement", "--field", "rate", "--value", "nan"},
     "dofc/measurement",
     "not_finite",
     1,
     1},
    {"MeasurementStep1e18",
     {"--topic", "measurement", "--field", "step", "--value", "1e18"},
     "dofc/measurement",
     "step_out_of_window",
     1,
     1},
    {"SensorNan",
     {"--topic", "sensor", "--field", "rate", "--value", "nan"},
     "dofc/sensor",
     "not_finite",
     1,
     3},
    // Every pair reads every gain row.
    {"GainEpoch999C1Is1e6",
     {"--topic", "gain", "--field", "c1", "--value", "1e6"},
     "dofc/gain",
     "gain_out_of_bound",
     2,
     2},
    {"GainEpoch999C1Nan",
     {"--topic", "gain", "--field", "c1", "--value", "nan"},
     "dofc/gain",
     "not_finite",
     2,
     2},
    {"GainEpoch999WrongLengths",
     {"--topic", "gain", "--field", "lengths"},
     "dofc/gain",
     "bad_length",
     2,
     2},
    {"GainEpoch999FromASecondWriter", {"--topic", "gain"}, "dofc/gain", "second_writer", 2, 2},
    // The coordinator and both pairs act on the plant's status (the plant reads status only
    // before step 0).
    {"StatusPlantDone", {"--topic", "status"}, "dofc/status", "second_writer", 3, 4},
};

INSTANTIATE_TEST_SUITE_P(Table, HostileRow, ::testing::ValuesIn(kRows),
                         [](const ::testing::TestParamInfo<Attack>& i) {
                           return std::string(i.param.name);
                         });

// The launcher follows the plant's live figures (its progress line) and step (crash and link-cut
// schedules) from dofc/status: a forged running-plant status with a negative latency is refused
// there too (said once on stderr), as by the nodes, and the run goes on.
TEST_F(HostileTest, TheLauncherRefusesAForgedProgressAndKeepsItsLine) {
  const std::string sc = Scenario("run { mode: LOCKSTEP rate_hz: 100 duration_s: 100 }");
  // -v: the launcher watches dofc/status (a fifth reader of the intruder's status).
  const json report =
      RunWith(sc, {"--topic", "status", "--field", "latency_p50_us", "--value", "-5"}, 0,
              /*readers=*/5, /*insider=*/true, "-v");
  ASSERT_TRUE(report.is_object());
  // The coordinator and both pairs refuse it too: their status readers keep 8 samples per name
  // (kStatusReaderHistoryDepth), so the plant's next status cannot displace it before they take
  // it (with depth 1 they refused it 0 to 3 times).
  const json refused = report["network"]["refused"];
  EXPECT_EQ(refused, json({{"dofc/status", {{"invalid_value", 3}}}})) << refused.dump(2);
  const std::string log = Text(Dir("run.log"));
  EXPECT_THAT(log, HasSubstr("warning: refused a dofc/status sample of 'plant' (invalid_value)"))
      << log;
  EXPECT_THAT(log, HasSubstr("t 100.00/100.00s 100%")) << log;
}

// Realtime: a command stamped step 1e18 used to make the watchdog zero actuator 2 for good.
TEST_F(HostileTest, RealtimeCommandWithAFarStepLeavesTheLoopAsClean) {
  const std::string sc = Scenario("run { mode: REALTIME rate_hz: 100 duration_s: 5 }");
  const json report = RunWith(sc, {"--topic", "command", "--field", "step", "--value", "1e18"});
  ASSERT_TRUE(report.is_object());
  // Refused once, by its step; or, when its single sample overtook the plant's discovery of the
  // intruder's writer (seen once on a loaded machine), as an unknown writer: refused either way.
  const json refused = report["network"]["refused"];
  EXPECT_THAT(refused.dump(), ::testing::AnyOf(
                                  json({{"dofc/command", {{"step_out_of_window", 1}}}}).dump(),
                                  json({{"dofc/command", {{"unknown_writer", 1}}}}).dump()));
  EXPECT_EQ(report["loop"]["events"], json::array()) << "no watchdog event";
  const auto t = Csv(dir_ / "run" / "trajectory.csv");
  ASSERT_EQ(t.size(), 501u);
  for (const auto& row : t) {
    for (double v : row) ASSERT_TRUE(std::isfinite(v));
  }
  // The energy decays like the clean (offline) loop's: at most 15 % above it after 5 s.
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  const auto clean = Csv(Dir("sim.csv"));
  EXPECT_LT(t.back()[2], 0.75 * t.front()[2]);
  EXPECT_LT(t.back()[2], 1.15 * clean.back()[2]);
}

// A plain run's first-comer hole, closed by the run's key (RunMembership): an intruder without
// the key floods station 2's sensor samples from before the plant's first sample on. Writer pins
// alone pinned the intruder (the first writer) and refused the real plant as second_writer as
// long as it kept writing; now the pair refuses the intruder as foreign_writer, follows the
// plant, and the loop damps as designed.
TEST_F(HostileTest, ASensorWriterBeforeThePlantIsForeignAndThePairFollowsThePlant) {
  const std::string sc = Scenario("run { mode: REALTIME rate_hz: 100 duration_s: 6 }");
  // Samples of zero motion: a pair that followed them would not damp station 2.
  const json report = RunWith(sc,
                              {"--topic", "sensor", "--before-plant", "1", "--field", "rate",
                               "--value", "0", "--at-step", "400"},
                              0, /*readers=*/3, /*insider=*/false);
  ASSERT_TRUE(report.is_object());
  const std::string log = Text(Dir("intruder.log"));
  EXPECT_THAT(log, HasSubstr("the first before the plant's first")) << log;
  const json refused = report["network"]["refused"];
  ASSERT_EQ(refused.size(), 1u) << refused.dump(2);
  ASSERT_TRUE(refused.contains("dofc/sensor")) << refused.dump(2);
  // Refused as foreign; a first sample that overtook the pair's discovery of the intruder's
  // writer as unknown: refused either way, and never as the plant's second writer.
  for (const auto& [reason, count] : refused["dofc/sensor"].items()) {
    EXPECT_TRUE(reason == "foreign_writer" || reason == "unknown_writer") << reason;
  }
  ASSERT_TRUE(refused["dofc/sensor"].contains("foreign_writer")) << refused.dump(2);
  // About 2 ms apart for 4 s: hundreds, all but the overtaking first.
  EXPECT_GT(refused["dofc/sensor"]["foreign_writer"].get<int>(), 100) << refused.dump(2);
  for (const auto& w : report["network"]["refused_writers"]) {
    EXPECT_EQ(w["topic"], "dofc/sensor");
    EXPECT_NE(w["reason"], "second_writer");
  }
  // The loop damps as designed: every mode's measured damping is there and near the prediction.
  ASSERT_FALSE(report["modes"].empty());
  for (const auto& m : report["modes"]) {
    ASSERT_TRUE(m["measured_damping_ratio"].is_number()) << m.dump();
    const double predicted = m["predicted_damping_ratio"].get<double>();
    EXPECT_NEAR(m["measured_damping_ratio"].get<double>(), predicted, 0.25 * predicted) << m.dump();
  }
}

// The death of a node no crash rule planned makes the launcher fail, naming it.
TEST_F(HostileTest, AnUnplannedDeathOfTheCoordinatorFailsTheRun) {
  const std::string sc = Scenario("run { mode: REALTIME rate_hz: 100 duration_s: 3 }");
  Background run({"testbed", "run", sc, "--out", Dir("run"), "-q"}, Dir("run.log"));
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  pid_t coordinator = -1;
  while (coordinator < 0 && std::chrono::steady_clock::now() < end) {
    if (fs::exists(dir_ / "run" / "nodes.json")) {
      try {
        for (const auto& n : Read(dir_ / "run" / "nodes.json")) {
          if (n["name"] == "coordinator") coordinator = n["pid"].get<pid_t>();
        }
      } catch (const json::exception&) {
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GT(coordinator, 0);
  // Once the plant runs (the coordinator has published its gains by then).
  ASSERT_TRUE(WaitForText(dir_ / "run" / "plant.log", "running", std::chrono::seconds(60)));
  ASSERT_EQ(kill(coordinator, SIGKILL), 0);
  EXPECT_EQ(run.Wait(std::chrono::seconds(90)), 1);
  const std::string log = Text(Dir("run.log"));
  EXPECT_THAT(log, HasSubstr("coordinator"));
  EXPECT_THAT(log, HasSubstr("exited with 137"));
  const json report = Read(dir_ / "run" / "report.json");
  ASSERT_EQ(report["unplanned_exits"].size(), 1u) << report["unplanned_exits"];
  EXPECT_EQ(report["unplanned_exits"][0]["name"], "coordinator");
  EXPECT_EQ(report["unplanned_exits"][0]["exit_code"], 137);
}

}  // namespace
