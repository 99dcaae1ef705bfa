// Fault injection in the live testbed (issue: delay and loss scenarios): real processes on
// DDS, the injector on the receiving side of every node, checked against the sampled-data
// model of the same delays (dofc simulate), against binomial and Gilbert–Elliott statistics,
// against the design engine's delay margin, and through a pair crash with degraded-mode epochs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::RunDofc;
using nlohmann::json;
using ::testing::HasSubstr;

constexpr const char* kEx21 = dofc::testing::kEx21Scenario;

class NetworkTest : public dofc::testing::TestbedFixture {
 protected:
  // Writes a scenario (Ex. 2.1 unless `base` is given) with `run` and `network` sections.
  std::string Scenario(const std::string& name, const std::string& run,
                       const std::string& network, const std::string& base = kEx21) {
    const fs::path p = dir_ / (name + ".pbtxt");
    std::ofstream(p) << base << run << "\n" << network << "\n";
    return p.string();
  }
  // Runs the testbed on `scenario` into Dir(name); returns the report.
  // `exit_code`: 0, or 4 for a run that is meant to diverge.
  json Run(const std::string& scenario, const std::string& name,
           std::vector<std::string> extra = {}, int exit_code = 0) {
    std::vector<std::string> args = {"testbed", "run", scenario, "--out", Dir(name)};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto r = RunDofc(args, std::chrono::seconds(280));
    EXPECT_EQ(r.exit_code, exit_code) << r;
    if (r.exit_code != exit_code) return json();
    return Read(dir_ / name / "report.json");
  }
  // The testbed trajectory against `dofc simulate` of the same scenario (same delays).
  double DifferenceToOffline(const std::string& scenario, const std::string& name) {
    const auto sim = RunDofc({"simulate", scenario, "--out", Dir(name + ".csv")});
    EXPECT_EQ(sim.exit_code, 0) << sim;
    return MaxDifference(Csv(dir_ / name / "trajectory.csv"), Csv(dir_ / (name + ".csv")));
  }
  static const json* FindLink(const json& report, const std::string& from, const std::string& to,
                              const std::string& topic) {
    for (const auto& l : report["network"]["links"]) {
      if (l["from"] == from && l["to"] == to && l["topic"] == topic) return &l;
    }
    return nullptr;
  }
  // Least-squares slope of log(energy) over rows [begin, end) of a trajectory [1/step].
  static double LogEnergySlope(const std::vector<std::vector<double>>& t, size_t begin,
                               size_t end) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double n = static_cast<double>(end - begin);
    for (size_t k = begin; k < end; ++k) {
      const double x = static_cast<double>(k), y = std::log(t[k][2]);
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
    }
    return (n * sxy - sx * sy) / (n * sxx - sx * sx);
  }
};

TEST_F(NetworkTest, CommandDelayOfDStepsIsExactlyTheSampledLoopWithDSteps) {
  // Contract: `to: "plant"` delays the actuator commands alone; in lockstep a delay of d
  // periods means the command of step k acts over step k + d.
  const std::string s = Scenario("delay3", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 10 }",
                                 "network { rule { to: \"plant\" delay_ms: 30 } }");
  const json report = Run(s, "delay3");
  ASSERT_FALSE(report.is_null());
  EXPECT_LT(DifferenceToOffline(s, "delay3"), 1e-12);
  EXPECT_EQ(report["loop_delay_steps"]["max"], 3);
  EXPECT_EQ(report["network"]["injected"]["delayed"], 2 * 1000);
  EXPECT_EQ(report["network"]["injected"]["injected_dropped"], 0);
  EXPECT_EQ(report["network"]["command_age_steps"]["p50"], 3);
  EXPECT_EQ(report["network"]["command_age_steps"]["max"], 3);
  // The measured damping follows the delayed loop's prediction, not the undelayed one.
  ASSERT_EQ(report["modes"].size(), 2u);
  for (const auto& m : report["modes"]) {
    const double p = m["predicted_damping_ratio"];
    EXPECT_NEAR(m["measured_damping_ratio"].get<double>(), p, 0.02 * p) << m;
  }
}

TEST_F(NetworkTest, DelaysOnEveryKindOfLinkComposeAsTheOfflineModel) {
  // Sensor link to sa-2 (1 step), measurement sa-9 -> sa-2 (2 steps), command sa-9 -> plant
  // (1 step): each term of each command has its own delay.
  const std::string s = Scenario(
      "mixed", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 8 }",
      "network {\n"
      "  rule { from: \"plant\" to: \"sa-2\" delay_ms: 10 }\n"
      "  rule { from: \"sa-9\" to: \"sa-2\" topic: \"dofc/measurement\" delay_ms: 20 }\n"
      "  rule { from: \"sa-9\" to: \"plant\" delay_ms: 10 }\n"
      "}");
  const json report = Run(s, "mixed");
  ASSERT_FALSE(report.is_null());
  EXPECT_LT(DifferenceToOffline(s, "mixed"), 1e-12);
  // sa-2's row: its own term 1 (sensor), sa-9's term 2 (measurement); sa-9's row: own 1
  // (command), sa-2's term 1 + 1 (sensor of sa-2, command of sa-9).
  EXPECT_EQ(report["loop_delay_steps"]["max"], 2);
}

TEST_F(NetworkTest, BernoulliLossIsWithinTheBinomialBoundAndReproducibleBySeed) {
  const std::string s =
      Scenario("loss", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 20 }",
               "network { seed: 7 rule { from: \"sa-2\" to: \"sa-9\" loss: 0.2 } }");
  const json a = Run(s, "loss-a");
  const json b = Run(s, "loss-b");
  ASSERT_FALSE(a.is_null());
  ASSERT_FALSE(b.is_null());
  const json* link = FindLink(a, "sa-2", "sa-9", "dofc/measurement");
  ASSERT_NE(link, nullptr) << a["network"].dump(2);
  const double n = (*link)["received"].get<double>();
  EXPECT_EQ(n, 2000);
  const double rate = (*link)["injected_dropped"]["loss"].get<double>() / n;
  EXPECT_NEAR(rate, 0.2, 4.5 * std::sqrt(0.2 * 0.8 / n));
  EXPECT_EQ((*link)["not_arrived"], 0);  // nothing lost by DDS itself
  EXPECT_EQ(a["network"]["dds_sample_lost"], 0);
  // Other links untouched.
  const json* other = FindLink(a, "sa-9", "sa-2", "dofc/measurement");
  ASSERT_NE(other, nullptr);
  EXPECT_EQ((*other)["injected_dropped"]["total"], 0);
  // Same seed, same run, bit for bit.
  EXPECT_EQ(MaxDifference(Csv(dir_ / "loss-a" / "trajectory.csv"),
                          Csv(dir_ / "loss-b" / "trajectory.csv")),
            0.0);
  EXPECT_LT(a["energy"]["final"].get<double>(), 0.5 * a["energy"]["initial"].get<double>());
}

TEST_F(NetworkTest, GilbertElliottLossComesInBurstsOfTheConfiguredMeanLength) {
  const std::string s = Scenario(
      "burst", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 30 }",
      "network { seed: 3 rule { from: \"sa-9\" to: \"plant\"\n"
      "  burst_loss { p_good_to_bad: 0.05 p_bad_to_good: 0.25 } } }");
  const json report = Run(s, "burst");
  ASSERT_FALSE(report.is_null());
  const json* link = FindLink(report, "sa-9", "plant", "dofc/command");
  ASSERT_NE(link, nullptr);
  const double bursts = (*link)["drop_runs"]["count"].get<double>();
  ASSERT_GT(bursts, 50);
  // Geometric lengths, mean 1 / p_bad_to_good = 4, std sqrt(1 - p) / p = 3.46.
  EXPECT_NEAR((*link)["drop_runs"]["mean_length"].get<double>(), 4.0,
              4.5 * 3.46 / std::sqrt(bursts));
  // Stationary loss p = p_gb / (p_gb + p_bg); the chain's correlation (lambda = 1 - p_gb - p_bg
  // = 0.7) widens the fraction's std by sqrt((1 + lambda) / (1 - lambda)): 0.016 at 3000
  // samples, and the bound 4.5 of them (seeded).
  const double lost = (*link)["injected_dropped"]["burst"].get<double>() / 3000.0;
  const double p = 0.05 / 0.30, lambda = 0.7;
  EXPECT_NEAR(lost, p, 4.5 * std::sqrt(p * (1 - p) / 3000.0 * (1 + lambda) / (1 - lambda)));
  // The plant held nothing from a lost command: it applied the newest one it had.
  EXPECT_GT(report["network"]["command_age_steps"]["max"].get<int>(), 4);
}

TEST_F(NetworkTest, TestbedDecaysBelowThePredictedDelayMarginAndGrowsAboveIt) {
  // Ex. 2.1 sampled at 20 Hz: the design engine's margin k; the testbed with a command delay of
  // k - 1 periods decays, with k + 1 it grows.
  const std::string base = Scenario("margin", "run { mode: LOCKSTEP rate_hz: 20 duration_s: 60 }", "");
  const auto d = RunDofc({"design", base, "--delay-margin", "--json"});
  ASSERT_EQ(d.exit_code, 0) << d;
  const json design = json::parse(d.out);
  const int k = design["delay_margin_steps"].get<int>();
  ASSERT_GE(k, 2) << design["delay_margin"].dump(2);
  EXPECT_DOUBLE_EQ(design["delay_margin_s"].get<double>(), k / 20.0);
  for (int delay : {k - 1, k + 1}) {
    const std::string name = "margin" + std::to_string(delay);
    const std::string s = Scenario(
        name, "run { mode: LOCKSTEP rate_hz: 20 duration_s: 60 }",
        "network { rule { to: \"plant\" delay_ms: " + std::to_string(delay * 50) + " } }");
    // Past the margin the plant diverges: exit 4, the verdict says so and agrees.
    const json report = Run(s, name, {}, delay < k ? 0 : 4);
    ASSERT_FALSE(report.is_null());
    EXPECT_EQ(report["verdict"]["observed"], delay < k ? "decaying" : "diverged");
    EXPECT_EQ(report["verdict"]["predicted_stable"], delay < k);
    EXPECT_EQ(report["verdict"]["agrees"], true);
    const auto t = Csv(dir_ / name / "trajectory.csv");
    const double slope = LogEnergySlope(t, t.size() / 2, t.size());
    const double rho = report["sampled_spectral_radius"].get<double>();
    if (delay < k) {
      EXPECT_LT(rho, 1.0);
      EXPECT_LT(slope, 0.0) << "delay " << delay;
      EXPECT_LT(report["energy"]["final"].get<double>(), report["energy"]["initial"].get<double>());
    } else {
      EXPECT_GT(rho, 1.0);
      EXPECT_GT(slope, 0.0) << "delay " << delay;
      // The growth is the predicted one: energy ~ rho^(2k) once the unstable mode dominates.
      EXPECT_NEAR(slope, 2.0 * std::log(rho), 0.25 * 2.0 * std::log(rho));
    }
  }
}

TEST_F(NetworkTest, BadFaultRulesAreRefusedBeforeLaunch) {
  const std::string s = Scenario("bad", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 1 }",
                                 "network {\n  rule { to: \"sa-4\" delay_ms: 10 }\n}");
  const auto r = RunDofc({"testbed", "run", s, "--out", Dir("bad")});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr(s + ":11: network.rule[0].to = \"sa-4\": no pair at station 4"));
  EXPECT_FALSE(fs::exists(dir_ / "bad" / "nodes.json"));
  const std::string p = Scenario("badp", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 1 }",
                                 "network {\n  rule { loss: -0.1 }\n}");
  const auto r2 = RunDofc({"testbed", "run", p, "--out", Dir("badp")});
  EXPECT_EQ(r2.exit_code, 2) << r2;
  EXPECT_THAT(r2.err, HasSubstr(p + ":11: network.rule: loss = -0.1, expected a probability"));
}

TEST_F(NetworkTest, CyclonesOwnWireLossShowsAsLateDataNotAsLoss) {
  // The coarse knob for comparison: Cyclone drops 5 % of all outgoing packets of every node.
  // The reliable cycle topics repair it, so nothing is lost (DDS or injected) — the loss shows
  // as repair latency (a heartbeat round, ~100 ms) and, past the pairs' 0.2 s lockstep peer
  // deadline, as held terms; the loop stays close to the offline one.
  const std::string s = Scenario("xmit", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 3 }",
                                 "network { xmit_loss: 0.05 }");
  // A repair can take a few heartbeat rounds (seen: up to 0.5 s); a 2 s watchdog keeps the
  // actuators on through them.
  const json report = Run(s, "xmit", {"--watchdog", "2"});
  ASSERT_FALSE(report.is_null());
  EXPECT_EQ(report["network"]["xmit_loss"], 0.05);
  EXPECT_EQ(report["network"]["injected"]["injected_dropped"], 0);
  EXPECT_EQ(report["network"]["dds_sample_lost"], 0);
  EXPECT_EQ(report["loop"]["missing"], 0);
  EXPECT_GT(report["loop"]["latency_us"]["max"].get<double>(), 20'000.0)
      << "no packet was repaired: is XmitLossiness in effect?";
  const auto sim = RunDofc({"simulate", s, "--out", Dir("xmit.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  const auto offline = Csv(dir_ / "xmit.csv");
  EXPECT_NEAR(report["energy"]["final"].get<double>(), offline.back()[2],
              0.05 * offline.back()[2]);
}

TEST_F(NetworkTest, KilledPairIsDesignedAroundAndGetsItsRowBackWhenRestarted) {
  // Three pairs, realtime; sa-5 is SIGKILLed at 2 s and restarted at 5 s. The coordinator sees
  // its liveliness go, distributes the design for stations 2 and 9 (epoch 2), and when sa-5 is
  // back (it reads its empty epoch-2 row from the transient-local history and says READY), the
  // original design returns (epoch 3). The structure keeps decaying throughout.
  const std::string s = Scenario("crash", "run { mode: REALTIME rate_hz: 100 duration_s: 9 }",
                                 "network { crash { node: \"sa-5\" at_s: 2 restart_s: 5 } }",
                                 dofc::testing::kThreePairScenario);
  const json report = Run(s, "crash");
  ASSERT_FALSE(report.is_null());
  ASSERT_EQ(report["faults"].size(), 2u) << report["faults"].dump(2);
  const json& kill = report["faults"][0];
  const json& restart = report["faults"][1];
  EXPECT_EQ(kill["event"], "crash");
  EXPECT_EQ(kill["node"], "sa-5");
  EXPECT_TRUE(kill["sent"].get<bool>());
  EXPECT_EQ(restart["event"], "restart");
  const int64_t kill_step = kill["step"];
  const int64_t restart_step = restart["step"];
  EXPECT_GE(kill_step, 200);
  EXPECT_LT(kill_step, 260);  // the launcher follows the plant's status (every 10 ms)
  // Epochs: full, survivors, full again.
  const json& epochs = report["epochs"];
  ASSERT_GE(epochs.size(), 3u) << epochs.dump(2);
  EXPECT_EQ(epochs[0]["stations"], json({2, 5, 9}));
  EXPECT_EQ(epochs[1]["stations"], json({2, 9}));
  EXPECT_THAT(epochs[1]["reason"].get<std::string>(), HasSubstr("pairs down: 5"));
  EXPECT_EQ(epochs[2]["stations"], json({2, 5, 9}));
  EXPECT_EQ(epochs[2]["reason"], "all pairs back");
  const json co = Read(dir_ / "crash" / "coordinator.json");
  EXPECT_THAT(co["epochs"][1]["method"].get<std::string>(), HasSubstr("precomputed"));
  EXPECT_EQ(co["epochs"][2]["method"], "original design");
  EXPECT_EQ(co["contingencies_precomputed"], 3);
  // The documented bound: switched to the survivors' gains within 1.5 s of the kill (lease 1 s
  // + activation margin + scheduling slack on a loaded machine).
  const int64_t switched = epochs[1]["activation_step"];
  EXPECT_GT(switched, kill_step);
  EXPECT_LE(switched - kill_step, 150) << "kill at " << kill_step << ", epoch 2 from " << switched;
  ASSERT_FALSE(epochs[1]["all_pairs_step"].is_null()) << epochs.dump(2);
  EXPECT_LE(epochs[1]["all_pairs_step"].get<int64_t>(), switched + 2);
  ASSERT_FALSE(epochs[2]["all_pairs_step"].is_null()) << epochs.dump(2);
  EXPECT_GT(epochs[2]["first_step"].get<int64_t>(), restart_step);
  // The restarted process is a second sa-5; the first one died of SIGKILL.
  EXPECT_EQ(ExitCodes(report, "sa-5"), (std::vector<int>{128 + 9, 0}));
  // The energy decays through the failure and after the return.
  ExpectDecaysThrough(dir_ / "crash", kill_step, switched, restart_step);
}

TEST_F(NetworkTest, SweepReportsMeasuredAgainstPredictedDampingOverTheGrid) {
  const std::string s = Scenario("sweep", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 10 }", "");
  const auto r = RunDofc({"testbed", "sweep", s, "--delay", "0:100ms:50ms", "--loss", "0:0.2:0.2",
                          "--out", Dir("sweep")},
                         std::chrono::seconds(500));
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_THAT(r.out, HasSubstr("6 points, 0 failed"));
  const json sweep = Read(dir_ / "sweep" / "sweep.json");
  ASSERT_EQ(sweep["points"].size(), 6u);
  double previous = 1.0;
  for (const auto& p : sweep["points"]) {
    ASSERT_EQ(p["exit_code"], 0) << p;
    const double loss = p["loss"];
    ASSERT_EQ(p["modes"].size(), 2u);
    for (const auto& m : p["modes"]) {
      const double predicted = m["predicted_damping_ratio"];
      // Lossless: the lagged identification is exact; with loss (held commands) the loop is
      // time-varying and the envelope is measured against the lossless prediction.
      EXPECT_NEAR(m["measured_damping_ratio"].get<double>(), predicted,
                  (loss > 0 ? 0.1 : 0.01) * predicted)
          << p["delay_ms"] << " ms, loss " << loss << ": " << m;
    }
    if (loss == 0) {
      // More delay, less damping of mode 1 (and the prediction knows the delay).
      const double z1 = p["modes"][0]["predicted_damping_ratio"];
      EXPECT_LT(z1, previous);
      previous = z1;
      EXPECT_EQ(p["loop_delay_steps"]["max"], std::lround(p["delay_ms"].get<double>() / 10));
    } else {
      const double dropped = p["injected"]["injected_dropped"];
      const double n = 2 * 1000;  // two pairs' commands
      EXPECT_NEAR(dropped / n, 0.2, 4.5 * std::sqrt(0.2 * 0.8 / n)) << p;
    }
  }
  // sweep.html: damping vs delay per loss, vs loss per delay; predicted lines, measured points.
  std::ifstream html_file(dir_ / "sweep" / "sweep.html");
  std::stringstream html;
  html << html_file.rdbuf();
  for (const char* id : {"fig-sweep-delay-loss0", "fig-sweep-delay-loss0.2",
                         "fig-sweep-loss-delay0", "fig-sweep-loss-delay50"}) {
    EXPECT_THAT(html.str(), HasSubstr(std::string("id=\"") + id + "\"")) << id;
  }
  EXPECT_THAT(html.str(), HasSubstr("data-name=\"mode 1 measured\" data-points=\"3\""));
  EXPECT_THAT(html.str(), HasSubstr("class=\"marker\""));
  // sweep.csv names its units; every point of this grid is predicted stable.
  std::ifstream csv_file(dir_ / "sweep" / "sweep.csv");
  std::string header;
  std::getline(csv_file, header);
  EXPECT_EQ(header,
            "delay_ms,loss,mode,frequency_rad_s,predicted_damping_ratio,measured_damping_ratio,"
            "energy_initial_J,energy_final_J,sampled_spectral_radius,predicted,status");
  for (std::string row; std::getline(csv_file, row);) {
    EXPECT_THAT(row, HasSubstr(",stable,")) << row;
    EXPECT_THAT(row, Not(HasSubstr("predicted unstable"))) << row;
  }
  const auto bad = RunDofc({"testbed", "sweep", s, "--delay", "0:40ms:-5ms"});
  EXPECT_EQ(bad.exit_code, 2) << bad;
  EXPECT_THAT(bad.err, HasSubstr("sweep: --delay '0:40ms:-5ms': got from 0 to 40 step -5, "
                                 "expected step > 0"));
}

TEST_F(NetworkTest, PartitionCutsAPairOffForItsWindowOnly) {
  // sa-9 is cut off from everyone for run times [2, 3) s: its sensor samples, its measurements
  // to sa-2 and its commands to the plant are dropped for those 100 steps, counted as
  // partition drops; before and after, nothing is touched. Lockstep and seeded: reproducible.
  const std::string s = Scenario(
      "cut", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 6 }",
      "network { partition { nodes: [\"sa-9\"] start_s: 2 end_s: 3 } max_data_age_ms: 50 }");
  const json report = Run(s, "cut");
  ASSERT_FALSE(report.is_null());
  for (const auto& [from, to, topic] :
       std::vector<std::tuple<std::string, std::string, std::string>>{
           {"plant", "sa-9", "dofc/sensor"},
           {"sa-9", "sa-2", "dofc/measurement"},
           {"sa-9", "plant", "dofc/command"},
           {"sa-2", "sa-9", "dofc/measurement"}}) {
    const json* link = FindLink(report, from, to, topic);
    ASSERT_NE(link, nullptr) << from << " -> " << to << " " << topic;
    EXPECT_EQ((*link)["injected_dropped"]["partition"], 100) << from << " -> " << to;
    EXPECT_EQ((*link)["drop_runs"]["max_length"], 100) << from << " -> " << to;
  }
  const json* inside = FindLink(report, "sa-2", "plant", "dofc/command");
  ASSERT_NE(inside, nullptr);
  EXPECT_EQ((*inside)["injected_dropped"]["total"], 0);
  // The data-age limit (50 ms = 5 steps): sa-9's actuator gets no stale command for long.
  EXPECT_GE(report["loop"]["too_old"].get<int>(), 90);
  EXPECT_LE(report["network"]["command_age_steps"]["max"].get<int>(), 5);
}

TEST_F(NetworkTest, RealtimeJitteredCommandDelayShowsInTheAgeDistribution) {
  // Realtime, 100 Hz: every command delayed 20 ms plus uniform jitter up to 10 ms, in wall
  // time. The plant applies the newest command delivered, so the applied commands are 2 to 4
  // steps old (20-30 ms, plus the loop's own latency and the plant's half-period collection).
  const std::string s = Scenario(
      "rtjitter", "run { mode: REALTIME rate_hz: 100 duration_s: 8 }",
      "network { seed: 5 rule { to: \"plant\" delay_ms: 20\n"
      "  jitter { distribution: UNIFORM scale_ms: 10 } } }");
  const json report = Run(s, "rtjitter");
  ASSERT_FALSE(report.is_null());
  const json& age = report["network"]["command_age_steps"];
  EXPECT_GE(age["p50"].get<int>(), 2) << age;
  EXPECT_LE(age["p50"].get<int>(), 3) << age;
  // The tail also holds the loaded machine's scheduling delays (2 cores shared with builds):
  // a bound, not the figure under test.
  EXPECT_LE(age["p99"].get<int>(), 8) << age;
  // Every command that reached the plant was delayed (a realtime pair under load may skip a
  // step, so the count itself is not exactly 800 per pair).
  const json* link = FindLink(report, "sa-2", "plant", "dofc/command");
  ASSERT_NE(link, nullptr);
  EXPECT_EQ((*link)["delayed"], (*link)["received"]);
  EXPECT_GE((*link)["received"].get<int>(), 600);
  EXPECT_NEAR((*link)["delay_ms"]["mean"].get<double>(), 25.0, 1.0);
  EXPECT_LE((*link)["delay_ms"]["max"].get<double>(), 30.0);
  EXPECT_LT(report["energy"]["final"].get<double>(), 0.6 * report["energy"]["initial"].get<double>());
}

// Issue 18: a sweep point past the delay margin flies (its verdict is a result) and is marked
// predicted unstable in sweep.csv, never a plain status.
TEST_F(NetworkTest, SweepMarksPointsPastTheMarginPredictedUnstable) {
  const std::string s = Scenario("past", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 3 }", "");
  const auto r = RunDofc({"testbed", "sweep", s, "--delay", "600ms", "--out", Dir("past")},
                         std::chrono::seconds(300));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json sweep = Read(dir_ / "past" / "sweep.json");
  ASSERT_EQ(sweep["points"].size(), 1u);
  EXPECT_GE(sweep["points"][0]["sampled_spectral_radius"].get<double>(), 1.0);
  std::ifstream csv_file(dir_ / "past" / "sweep.csv");
  std::string header, row;
  std::getline(csv_file, header);
  int rows = 0;
  while (std::getline(csv_file, row)) {
    ++rows;
    EXPECT_THAT(row, HasSubstr(",unstable,")) << row;
    EXPECT_THAT(row, HasSubstr("(predicted unstable)")) << row;
  }
  EXPECT_EQ(rows, 2);  // two controlled modes
  EXPECT_THAT(r.out, HasSubstr("(predicted unstable)"));
  std::ifstream html_file(dir_ / "past" / "sweep.html");
  std::stringstream html;
  html << html_file.rdbuf();
  EXPECT_THAT(html.str(), HasSubstr("class=\"vmarker\""));
  EXPECT_THAT(html.str(), HasSubstr("predicted unstable from 600 ms"));
}

}  // namespace
