// The distributed testbed end to end: `dofc testbed run` starts the plant, the coordinator and
// one sa node per station as OS processes talking DDS; these tests check what a user sees in
// report.json and trajectory.csv, against an offline simulation of the same sampled loop.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::Alive;
using dofc::testing::Background;
using dofc::testing::RunDofc;
using dofc::testing::RunResult;
using dofc::testing::ScopedRunKey;
using nlohmann::json;
using ::testing::HasSubstr;

class TestbedTest : public dofc::testing::TestbedFixture {
 protected:
  // Writes `text` to dir_/file and returns the path.
  fs::path WriteScenario(const std::string& file, const std::string& text) {
    const fs::path path = dir_ / file;
    std::ofstream(path) << text;
    return path;
  }
};

std::string Slurp(const fs::path& p) {
  std::stringstream text;
  text << std::ifstream(p).rdbuf();
  return text.str();
}

TEST_F(TestbedTest, LockstepExample21MatchesTheOfflineLoop) {
  const auto r = RunDofc({"testbed", "run", "--out", Dir("run"), "--mode", "lockstep", "--rate",
                          "100", "--duration", "20"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  // Five processes (the recorder too), all exited cleanly.
  ASSERT_EQ(report["nodes"].size(), 5u);  // recorder, coordinator, 2 pairs, plant
  for (const auto& n : report["nodes"]) EXPECT_EQ(n["exit_code"], 0) << n;
  EXPECT_EQ(report["loop"]["steps"], 2000);
  EXPECT_EQ(report["loop"]["missing"], 0);
  // No wall-clock schedule in lockstep.
  EXPECT_TRUE(report["loop"]["schedule"].is_null()) << report["loop"];
  EXPECT_EQ(report["loop"]["overruns"], 0);
  // Fig. 2.2: the energy decays.
  EXPECT_LT(report["energy"]["final"].get<double>(), 0.5 * report["energy"]["initial"].get<double>());
  // Modes 1 and 2: measured damping within 5 % of the sampled-data prediction, which is the
  // thesis' 5.5 % and 3 % at 100 Hz.
  ASSERT_EQ(report["modes"].size(), 2u);
  for (const auto& m : report["modes"]) {
    const double p = m["predicted_damping_ratio"];
    EXPECT_NEAR(m["measured_damping_ratio"].get<double>(), p, 0.05 * p) << m;
  }
  EXPECT_NEAR(report["modes"][0]["predicted_damping_ratio"].get<double>(), 0.055, 1e-3);
  EXPECT_NEAR(report["modes"][1]["predicted_damping_ratio"].get<double>(), 0.030, 1e-3);
  // The plant trajectory equals the offline simulation of the same loop to rounding.
  const auto sim = RunDofc({"simulate", "--out", Dir("offline.csv"), "--rate", "100",
                            "--duration", "20"});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "run" / "trajectory.csv"), Csv(dir_ / "offline.csv")), 1e-12)
      << "largest difference between the testbed and the offline loop";
  ExpectNoneAlive(NodePids(dir_ / "run"));
}

TEST_F(TestbedTest, RealtimeAt200HzStaysStableAndReportsLatency) {
  const auto r = RunDofc({"testbed", "run", "--out", Dir("rt"), "--mode", "realtime", "--rate",
                          "200", "--duration", "15"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "rt" / "report.json");
  EXPECT_EQ(report["loop"]["mode"], "realtime");
  EXPECT_LT(report["energy"]["final"].get<double>(), 0.5 * report["energy"]["initial"].get<double>());
  for (const auto& m : report["modes"]) {
    const double p = m["predicted_damping_ratio"];
    EXPECT_NEAR(m["measured_damping_ratio"].get<double>(), p, 0.15 * p) << m;
  }
  const auto& lat = report["loop"]["latency_us"];
  EXPECT_GT(lat["p50"].get<double>(), 0.0);
  EXPECT_GE(lat["p99"].get<double>(), lat["p50"].get<double>());
  EXPECT_GE(lat["p999"].get<double>(), lat["p99"].get<double>());
  EXPECT_GE(lat["max"].get<double>(), lat["p999"].get<double>());
  // Uncensored: every command that arrived is timed, late ones too (and only those are in
  // late_latency_us); none missing here, so the timed ones are all 2 x 3000 but the overtaken.
  const json& loop = report["loop"];
  const auto timed = lat["samples"].get<int64_t>();
  const auto untimed = loop["untimed_commands"].get<int64_t>();
  EXPECT_LE(timed + untimed, 2 * 3000);
  EXPECT_GE(timed, 2 * 3000 - loop["late"].get<int64_t>());
  EXPECT_LE(loop["late_latency_us"]["samples"].get<int64_t>(), loop["late"].get<int64_t>());
  EXPECT_EQ(loop["plant_write_failures"], 0);
  const json plant = Read(dir_ / "rt" / "plant.json");
  EXPECT_EQ(plant["reaction"], "listener");
  EXPECT_EQ(Read(dir_ / "rt" / "run.json")["reaction"], "listener");
  // The schedule by default: catch-up, never re-anchored; its late steps counted (how many
  // depends on the machine).
  const json& schedule = loop["schedule"];
  ASSERT_TRUE(schedule.is_object()) << loop;
  EXPECT_EQ(schedule["policy"], "catch-up");
  EXPECT_EQ(schedule["slips"], 0);
  EXPECT_EQ(schedule["slipped_ms"], 0.0);
  EXPECT_EQ(schedule["overruns"], loop["overruns"]);
  EXPECT_EQ(plant["overruns"], loop["overruns"]);
  EXPECT_GE(schedule["after_deadline"].get<int64_t>(), schedule["overruns"].get<int64_t>());
  EXPECT_THAT(r.out, HasSubstr("steps behind schedule " + loop["overruns"].dump()));
}

// --schedule re-anchor: a step a whole period late moves the schedule instead of being caught
// up; each re-anchoring is an overrun still counted, and the time it skipped is reported.
// (Whether this machine overruns at all is not asserted: only that the counts agree.)
TEST_F(TestbedTest, ReAnchoredScheduleKeepsEveryLateStepCounted) {
  const auto r = RunDofc({"testbed", "run", "--out", Dir("ra"), "--mode", "realtime", "--rate",
                          "200", "--duration", "3", "--schedule", "re-anchor"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "ra" / "report.json");
  const json& schedule = report["loop"]["schedule"];
  ASSERT_TRUE(schedule.is_object()) << report["loop"];
  EXPECT_EQ(schedule["policy"], "re-anchor");
  const auto slips = schedule["slips"].get<int64_t>();
  EXPECT_EQ(slips, schedule["overruns"].get<int64_t>()) << "every overrun re-anchors";
  EXPECT_EQ(schedule["overruns"], report["loop"]["overruns"]);
  EXPECT_GE(schedule["after_deadline"].get<int64_t>(), slips);
  // Each re-anchoring skips more than a period (5 ms), and no more than the latest start.
  EXPECT_GE(schedule["slipped_ms"].get<double>(), 5.0 * static_cast<double>(slips));
  EXPECT_LE(schedule["slipped_ms"].get<double>(),
            schedule["max_behind_ms"].get<double>() * static_cast<double>(slips) + 1e-9);
  EXPECT_EQ(Read(dir_ / "ra" / "plant.json")["schedule"], schedule);
  EXPECT_EQ(report["loop"]["steps"], 600);
  // Not a policy: bad input before any process starts.
  const auto bad = RunDofc({"testbed", "run", "--out", Dir("ra-bad"), "--schedule", "slip"});
  EXPECT_EQ(bad.exit_code, 2) << bad;
  EXPECT_FALSE(fs::exists(dir_ / "ra-bad" / "nodes.json"));
}

// The plant's start gate: step 0 (and with it the realtime schedule) waits until every node is
// READY, the coordinator only once its contingency designs are done. Here no pair is started:
// the plant gives up after --start-timeout and names who it still waits for and what each said
// last; the coordinator, ready, is not named, and ends when the plant fails.
TEST_F(TestbedTest, PlantStartGateNamesTheNodesItStillWaitsFor) {
  const ScopedRunKey run_key;  // the nodes started here are one plain run
  std::random_device rd;
  const unsigned v = rd();
  const std::string domain = std::to_string(1 + v % 200);
  const std::string partition = "dofc-gate-" + std::to_string(getpid()) + "-" + std::to_string(v);
  const fs::path coordinator_log = dir_ / "coordinator.log";
  Background coordinator({"coordinator", "--domain", domain, "--partition", partition, "--out",
                          Dir("coordinator"), "--mode", "realtime"},
                         coordinator_log.string());
  ASSERT_TRUE(WaitForText(coordinator_log, "contingencies precomputed", std::chrono::seconds(60)))
      << Slurp(coordinator_log);
  const RunResult plant = RunDofc({"plant", "--domain", domain, "--partition", partition, "--mode",
                                   "realtime", "--start-timeout", "3", "--out", Dir("plant")},
                                  std::chrono::seconds(60));
  EXPECT_NE(plant.exit_code, 0) << plant;
  EXPECT_THAT(plant.err, HasSubstr("not ready after 3 s: sa-2 (no status seen) sa-9 (no status "
                                   "seen)"))
      << plant;
  EXPECT_THAT(plant.err, ::testing::Not(HasSubstr("coordinator ("))) << plant;
  EXPECT_EQ(coordinator.Wait(std::chrono::seconds(30)), 0) << Slurp(coordinator_log);
  const std::string log = Slurp(coordinator_log);
  EXPECT_LT(log.find("epoch 1 (initial design)"), log.find("2 contingencies precomputed")) << log;
}

// A plain run's loop nodes need the run's key (DOFC_RUN_KEY, which `dofc testbed run` sets): a
// node started without it, or with a malformed one, stops before joining DDS with a message that
// names the variable and what to do (exit 2).
TEST_F(TestbedTest, PlainNodesWithoutAValidRunKeyNameTheVariable) {
  const ScopedRunKey scoped;  // restores the environment afterwards
  unsetenv(ScopedRunKey::kVariable);
  for (const std::vector<std::string>& node :
       {std::vector<std::string>{"plant", "--domain", "7", "--partition", "nokey"},
        std::vector<std::string>{"sa", "--station", "2", "--domain", "7", "--partition", "nokey"},
        std::vector<std::string>{"coordinator", "--domain", "7", "--partition", "nokey"}}) {
    std::vector<std::string> args = node;
    args.insert(args.end(), {"--out", Dir("nokey-" + node[0])});
    const RunResult r = RunDofc(args, std::chrono::seconds(60));
    EXPECT_EQ(r.exit_code, 2) << r;
    EXPECT_THAT(r.err, HasSubstr("DOFC_RUN_KEY is not set")) << r;
    EXPECT_THAT(r.err, HasSubstr("dofc testbed run")) << r;
  }
  setenv(ScopedRunKey::kVariable, "abc", 1);
  const RunResult bad =
      RunDofc({"plant", "--domain", "7", "--partition", "badkey", "--out", Dir("badkey")},
              std::chrono::seconds(60));
  EXPECT_EQ(bad.exit_code, 2) << bad;
  EXPECT_THAT(bad.err, HasSubstr("DOFC_RUN_KEY is set but is not a run key (3 characters")) << bad;
}

// The nodes' two reactions (Cyclone listener, the default; waitset, --reaction waitset) fly the
// same loop: lockstep, both equal the offline loop (the listener's lockstep runs are the other
// tests of this file).
TEST_F(TestbedTest, WaitSetReactionFliesTheSameLockstepLoop) {
  const auto r = RunDofc({"testbed", "run", "--out", Dir("ws"), "--mode", "lockstep", "--rate",
                          "100", "--duration", "5", "--reaction", "waitset"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(Read(dir_ / "ws" / "plant.json")["reaction"], "waitset");
  EXPECT_EQ(Read(dir_ / "ws" / "run.json")["reaction"], "waitset");
  // A reaction that does not exist is bad input before any process starts, as an option or
  // from the environment.
  const auto bad = RunDofc({"testbed", "run", "--out", Dir("ws-bad"), "--reaction", "spin"});
  EXPECT_EQ(bad.exit_code, 2) << bad;
  setenv("DOFC_REACTION", "spin", 1);
  const auto bad_env = RunDofc({"testbed", "run", "--out", Dir("ws-bad-env")});
  unsetenv("DOFC_REACTION");
  EXPECT_EQ(bad_env.exit_code, 2) << bad_env;
  EXPECT_THAT(bad_env.err, HasSubstr("DOFC_REACTION is 'spin', expected 'listener' or 'waitset'"));
  EXPECT_FALSE(fs::exists(dir_ / "ws-bad-env" / "run.json"));
  const auto sim = RunDofc({"simulate", "--out", Dir("ws.csv"), "--rate", "100", "--duration",
                            "5"});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "ws" / "trajectory.csv"), Csv(dir_ / "ws.csv")), 1e-12);
}

// --rt-priority: Cyclone accepts the receive-thread scheduling and the plant's loop thread
// runs SCHED_FIFO (as root; otherwise every node warns and the run still flies).
TEST_F(TestbedTest, RealtimePriorityIsAppliedOrRefusedWithAWarning) {
  const auto r = RunDofc({"testbed", "run", "--out", Dir("fifo"), "--mode", "realtime", "--rate",
                          "100", "--duration", "2", "--rt-priority", "10"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json plant = Read(dir_ / "fifo" / "plant.json");
  if (geteuid() == 0) {
    EXPECT_EQ(plant["realtime_priority"], 10);
  } else {
    EXPECT_TRUE(plant["realtime_priority"].is_null());
    std::ifstream log(dir_ / "fifo" / "plant.log");
    std::stringstream text;
    text << log.rdbuf();
    EXPECT_THAT(text.str(), HasSubstr("running without real-time priority"));
  }
  const auto bad = RunDofc({"testbed", "run", "--out", Dir("fifo-bad"), "--rt-priority", "95"});
  EXPECT_EQ(bad.exit_code, 2) << bad;
}

TEST_F(TestbedTest, KilledPairIsZeroedByTheWatchdogAndReported) {
  const fs::path out = dir_ / "kill";
  Background launcher({"testbed", "run", "--out", out.string(), "--mode", "realtime", "--rate",
                       "100", "--duration", "12", "--watchdog", "0.2"},
                      Dir("launcher.log"));
  ASSERT_TRUE(WaitForText(out / "plant.log", "running", std::chrono::seconds(90)));
  std::this_thread::sleep_for(std::chrono::seconds(2));  // let the loop run a while first
  pid_t victim = -1;
  for (const auto& n : Read(out / "nodes.json")) {
    if (n["name"] == "sa-9") victim = n["pid"].get<pid_t>();
  }
  ASSERT_GT(victim, 0);
  ASSERT_EQ(kill(victim, SIGKILL), 0);
  // No crash rule planned the kill: the run completes, its report is written, and the launcher
  // exits 1 naming the dead pair (issue 14).
  ASSERT_EQ(launcher.Wait(std::chrono::seconds(120)), 1);
  const json report = Read(out / "report.json");
  ASSERT_EQ(report["unplanned_exits"].size(), 1u) << report["unplanned_exits"];
  EXPECT_EQ(report["unplanned_exits"][0]["name"], "sa-9");
  bool zeroed = false;
  for (const auto& e : report["loop"]["events"]) {
    if (e["station"] == 9 && e["event"] == "watchdog_zero") zeroed = true;
  }
  EXPECT_TRUE(zeroed) << report["loop"].dump(2);
  EXPECT_GT(report["loop"]["missing"].get<int>(), 100);
  for (const auto& n : report["nodes"]) {
    if (n["name"] == "sa-9") {
      EXPECT_EQ(n["exit_code"], 128 + SIGKILL);
    }
    if (n["name"] == "plant") {
      EXPECT_EQ(n["exit_code"], 0);
    }
  }
  ExpectNoneAlive(NodePids(out));
}

TEST_F(TestbedTest, CtrlCStopsEveryNode) {
  const fs::path out = dir_ / "int";
  Background launcher({"testbed", "run", "--out", out.string(), "--mode", "realtime",
                       "--duration", "60"},
                      Dir("launcher.log"));
  ASSERT_TRUE(WaitForText(out / "plant.log", "running", std::chrono::seconds(90)));
  const std::vector<pid_t> pids = NodePids(out);
  ASSERT_EQ(pids.size(), 5u);  // with the recorder
  launcher.Signal(SIGINT);
  EXPECT_EQ(launcher.Wait(std::chrono::seconds(20)), 130);
  ExpectNoneAlive(pids);
}

TEST_F(TestbedTest, ARunPastItsTimeLimitIsReportedAsFarAsItGotAndFails) {
  // Lockstep at 100 Hz for 3000 s: 300,000 steps, far more than 10 s of wall clock gives on
  // any machine this runs on. Past --time-limit every node is stopped, report.json judges what
  // ran (the verdict "interrupted", the limit and the steps named) and the launcher exits 1:
  // not 0 (it did not finish), not 130 (nobody interrupted it). The plant is stopped first,
  // while the pairs still send, so every step it ran had its commands.
  const fs::path out = dir_ / "tl";
  const auto r = RunDofc({"testbed", "run", "--out", out.string(), "--mode", "lockstep",
                          "--duration", "3000", "--time-limit", "10", "-q"},
                         std::chrono::seconds(120));
  EXPECT_EQ(r.exit_code, 1) << r;
  EXPECT_THAT(r.err, HasSubstr("did not finish within the time limit of 10 s (--time-limit)"));
  const json plant = Read(out / "plant.json");
  const auto steps = plant["steps"].get<int64_t>();
  ASSERT_GT(steps, 0);
  EXPECT_LT(steps, 300000);
  // A stop while the plant collects a step's commands is not a missing command.
  EXPECT_EQ(plant["missing"], 0);
  const json report = Read(out / "report.json");
  EXPECT_EQ(report["verdict"]["observed"], "interrupted");
  EXPECT_EQ(report["verdict"]["reason"],
            "the time limit of 10 s (--time-limit) passed after " + std::to_string(steps) +
                " of 300000 steps; the plant was stopped, then the other nodes");
  EXPECT_TRUE(fs::exists(out / "report.html"));
  ExpectNoneAlive(NodePids(out));
  // What ran is the start of the offline loop: its rows 0..steps-1 whole, then the state the
  // run stopped in, with the actuators at zero (the last two columns: u1, u2).
  auto run = Csv(out / "trajectory.csv");
  ASSERT_EQ(run.size(), static_cast<size_t>(steps + 1));
  const auto sim =
      RunDofc({"simulate", "--out", Dir("tl.csv"), "--duration", std::to_string(steps / 100 + 1)});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  auto offline = Csv(dir_ / "tl.csv");
  ASSERT_GT(offline.size(), run.size());
  offline.resize(run.size());
  ASSERT_GT(run.back().size(), 2u);
  EXPECT_EQ(run.back()[run.back().size() - 1], 0.0);
  EXPECT_EQ(run.back()[run.back().size() - 2], 0.0);
  for (auto* rows : {&run, &offline}) rows->back().resize(rows->back().size() - 2);
  EXPECT_LT(MaxDifference(run, offline), 1e-12);
}

TEST_F(TestbedTest, TwoTestbedsAtOnceDoNotInterfere) {
  // Both in lockstep: each must reproduce the offline loop exactly, which any cross-talk
  // (a command or sample from the other run) would break.
  Background a({"testbed", "run", "--out", Dir("a"), "--mode", "lockstep", "--duration", "8"},
               Dir("a.log"));
  Background b({"testbed", "run", "--out", Dir("b"), "--mode", "lockstep", "--duration", "8"},
               Dir("b.log"));
  ASSERT_EQ(a.Wait(std::chrono::seconds(240)), 0);
  ASSERT_EQ(b.Wait(std::chrono::seconds(240)), 0);
  const json ra = Read(dir_ / "a" / "run.json");
  const json rb = Read(dir_ / "b" / "run.json");
  EXPECT_NE(ra["partition"], rb["partition"]);
  const auto sim = RunDofc({"simulate", "--out", Dir("offline.csv"), "--duration", "8"});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  const auto offline = Csv(dir_ / "offline.csv");
  for (const char* run : {"a", "b"}) {
    EXPECT_LT(MaxDifference(Csv(dir_ / run / "trajectory.csv"), offline), 1e-12) << run;
  }
}

TEST_F(TestbedTest, CubicSpringsOnNewmarkDecayAndMatchTheOfflineLoop) {
  // Theorem 2.2: hardening springs h(y) = grad H, H >= 0, keep the DOFC loop stable. The plant
  // integrates the physical model with Newmark (Newton per step); the recorded modal energy
  // decays and the lockstep run equals `dofc simulate` with the same integrator.
  const fs::path scenario =
      WriteScenario("cubic.pbtxt",
                    "name: \"cubic\"\n"
                    "structure {\n"
                    "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
                    "  rayleigh { alpha: 0.005 beta: 0.0005 }\n"
                    "  cubic_ratio: 5\n"
                    "}\n"
                    "pairs { stations: [2, 9] }\n"
                    "design { added_damping: [0.05, 0.025] }\n"
                    "initial { modal_displacement: [2.0, 1.0] }\n"
                    "run { mode: LOCKSTEP rate_hz: 100 duration_s: 15 }\n");
  const auto r = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("nl")},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json plant = Read(dir_ / "nl" / "plant.json");
  EXPECT_THAT(plant["integrator"].get<std::string>(), HasSubstr("cubic springs"));
  EXPECT_EQ(plant["unconverged_steps"], 0);
  const json report = Read(dir_ / "nl" / "report.json");
  EXPECT_LT(report["energy"]["final"].get<double>(), 0.3 * report["energy"]["initial"].get<double>());
  const auto sim = RunDofc({"simulate", scenario.string(), "--out", Dir("nl.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_THAT(sim.out, HasSubstr("cubic springs"));
  EXPECT_LT(MaxDifference(Csv(dir_ / "nl" / "trajectory.csv"), Csv(dir_ / "nl.csv")), 1e-12);
}

TEST_F(TestbedTest, LargeNewmarkChainPreparedAheadOfTheCommandsIsTheOfflineLoopToTheBit) {
  // A chain long enough for the Newmark plant's Jacobi path (N >= 1024, h = 10 ms resolves its
  // highest mode): the plant node runs each step's command-independent part (Prepare) while the
  // pairs compute, and only the stations' rows once the commands are in; with
  // run.plant_threads 3 its passes also on two helper threads. `dofc simulate` steps without
  // Prepare, on one thread (the same scenario without plant_threads), so equal trajectory files
  // show the split changes nothing (every column, time_s included: both write k / rate).
  // 2100 DOF: above 2000 the design keeps n + max(n, 10) modes, not all N (whose sampled
  // certificate would be a dense 4000-state problem).
  const std::string text =
      "name: \"long\"\n"
      "structure {\n"
      "  chain { dof: 2100 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
      "  rayleigh { alpha: 0.01 beta: 0 }\n"
      "}\n"
      "pairs { stations: [400, 1300] }\n"
      "design { added_damping: [0.05, 0.05] }\n"
      "initial { modal_displacement: [1.0, 0.5] }\n"
      "run { mode: LOCKSTEP rate_hz: 100 duration_s: 3 integrator: NEWMARK";
  const fs::path threaded = WriteScenario("long3.pbtxt", text + " plant_threads: 3 }\n");
  const fs::path scenario = WriteScenario("long.pbtxt", text + " }\n");
  const auto r = RunDofc({"testbed", "run", threaded.string(), "--out", Dir("long")},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json plant = Read(dir_ / "long" / "plant.json");
  EXPECT_EQ(plant["integrator"], "Newmark average acceleration");
  EXPECT_EQ(plant["steps"], 300);
  EXPECT_EQ(plant["plant_threads"], 3);
  // 5 chunks a pass: the first batch of 4 is the caller's before the helpers are woken, so they
  // do at most the fifth, however the threads are scheduled (CI once saw 0.224 when a helper
  // could win the first batch).
  ASSERT_TRUE(plant["helper_share"].is_number()) << plant["helper_share"];
  EXPECT_GE(plant["helper_share"].get<double>(), 0.0);
  EXPECT_LE(plant["helper_share"].get<double>(), 0.2);
  const auto sim = RunDofc({"simulate", scenario.string(), "--out", Dir("long.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_EQ(Slurp(dir_ / "long" / "trajectory.csv"), Slurp(dir_ / "long.csv"));
  EXPECT_GT(Csv(dir_ / "long.csv").size(), 300u);
}

TEST_F(TestbedTest, BadScenarioIsRefusedBeforeAnyProcessStarts) {
  const fs::path scenario = dir_ / "bad.pbtxt";
  {
    std::ofstream f(scenario);
    f << "name: \"bad\"\n"
         "structure {\n"
         "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
         "  modal_damping: 0.005\n"
         "}\n"
         "pairs { stations: [2, 11] }\n"
         "design { added_damping: [0.05, 0.025] }\n";
  }
  auto r = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("bad")});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr(scenario.string() + ":6: pairs.stations[2] = 11 is out of range"));
  EXPECT_FALSE(fs::exists(dir_ / "bad" / "nodes.json"));
  {
    std::ofstream f(scenario);
    f << "name: \"bad\"\nstructure { chain { dof: 3 masses: [1] springs: [1] boundary: "
         "FIXED_FIXED } }\npairs { stations: [1] }\ndesign { added_damping: [0.1] }\n"
         "colour: \"red\"\n";
  }
  r = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("bad")});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr(scenario.string() + ":5:"));
  EXPECT_THAT(r.err, HasSubstr("colour"));
  {
    std::ofstream f(scenario);
    f << "name: \"bad\"\npairs { stations: [1] }\ndesign { added_damping: [0.1] }\n";
  }
  r = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("bad")});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr("structure is missing"));
  {
    // Cubic springs need a damping model the physical integrator can represent.
    std::ofstream f(scenario);
    f << "name: \"bad\"\nstructure { chain { dof: 4 masses: [1] springs: [1] boundary: "
         "FIXED_FIXED }\n modal_damping: 0.01\n cubic_ratio: 2 }\npairs { stations: [1] }\n"
         "design { added_damping: [0.1] }\n";
  }
  r = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("bad")});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr("NEWMARK"));
  EXPECT_THAT(r.err, HasSubstr("modal"));
  EXPECT_FALSE(fs::exists(dir_ / "bad" / "nodes.json"));
}

// The coordinator loaded the scenario without the launcher's overrides: a 2e7-step scenario
// (refused above 1e7 steps) made it exit at once, and with --duration 2 the plant waited 60 s
// for its gain rows, then failed. Now every node gets the launcher's mode, rate and duration.
TEST_F(TestbedTest, CommandLineOverridesReachTheCoordinator) {
  const fs::path scenario = dir_ / "long.pbtxt";
  // Ex. 2.1 (8 lines), then the run on line 9.
  std::ofstream(scenario) << dofc::testing::kEx21Scenario
                          << "run { mode: REALTIME rate_hz: 100 duration_s: 200000 }\n";
  // Without the override the run is refused, before any process starts.
  auto r = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("refused")});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr(scenario.string() + ":9: run: duration 200000 s at 100 Hz is "
                                                   "2e+07 steps, expected 1 to 10000000 steps"));
  r = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("run"), "--mode", "lockstep",
               "--duration", "2"},
              std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  EXPECT_EQ(report["loop"]["steps"], 200);
  EXPECT_EQ(report["loop"]["mode"], "lockstep");
  for (const auto& n : report["nodes"]) EXPECT_EQ(n["exit_code"], 0) << n;
  std::stringstream log;
  log << std::ifstream(dir_ / "run" / "coordinator.log").rdbuf();
  EXPECT_THAT(log.str(), HasSubstr("epoch 1 (initial design)")) << log.str();
}

}  // namespace
