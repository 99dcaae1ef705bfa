// Multi-host testbed over Linux network namespaces (issue: multi-host and DDS Security): every
// node in its own namespace with its own address on a bridge, multicast off, unicast peers;
// the lockstep loop must be the loopback one, and a cut link must engage the degraded mode.
// Needs root (CI runs as root); skipped otherwise.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::RunDofc;
using nlohmann::json;
using ::testing::HasSubstr;

class NetnsTest : public dofc::testing::TestbedFixture {
 protected:
  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
    TestbedFixture::SetUp();
  }
  std::string Scenario(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / (name + ".pbtxt");
    std::ofstream(p) << text;
    return p.string();
  }
  // No namespace or bridge of the run is left behind.
  static void ExpectCleanedUp(const json& run) {
    for (const auto& [node, h] : run["netns"]["nodes"].items()) {
      EXPECT_FALSE(fs::exists("/run/netns/" + h["netns"].get<std::string>())) << node;
    }
    EXPECT_FALSE(fs::exists("/sys/class/net/" + run["netns"]["bridge"].get<std::string>()));
  }
};

TEST_F(NetnsTest, LockstepAcrossNamespacesIsTheLoopbackLoop) {
  const std::string sc =
      Scenario("ex21", std::string(dofc::testing::kEx21Scenario) +
                           "run { mode: LOCKSTEP rate_hz: 100 duration_s: 3 }\n");
  const auto r = RunDofc({"testbed", "run", sc, "--out", Dir("netns"), "--hosts", "netns", "-q"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_THAT(r.err, HasSubstr("in network namespaces"));
  const json run = Read(dir_ / "netns" / "run.json");
  const json report = Read(dir_ / "netns" / "report.json");
  // One namespace and address per node, all different, in one /26 with the bridge.
  std::set<std::string> addresses{run["netns"]["launcher_address"].get<std::string>()};
  for (const char* node : {"plant", "coordinator", "recorder", "sa-2", "sa-9"}) {
    ASSERT_TRUE(run["netns"]["nodes"].contains(node)) << run.dump(2);
    addresses.insert(run["netns"]["nodes"][node]["address"].get<std::string>());
    // Every node's traffic went over its own veth (counters read before teardown).
    const json& link = report["hosts"]["links"][node];
    EXPECT_GT(link["tx_packets"].get<int64_t>(), 100) << node << link;
    EXPECT_GT(link["rx_packets"].get<int64_t>(), 100) << node << link;
  }
  EXPECT_EQ(addresses.size(), 6u);
  // Each node was configured for its own address, multicast off, unicast peers.
  const std::string plant_log = [&] {
    std::ifstream f(dir_ / "netns" / "cyclone" / "plant.xml");
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }();
  EXPECT_THAT(plant_log, HasSubstr("<NetworkInterface address=\"" +
                                   run["netns"]["nodes"]["plant"]["address"].get<std::string>()));
  EXPECT_THAT(plant_log, HasSubstr("<AllowMulticast>false</AllowMulticast>"));
  EXPECT_THAT(plant_log, HasSubstr("<Peer address=\"" +
                                   run["netns"]["nodes"]["sa-9"]["address"].get<std::string>()));
  // The loop is the loopback one: lockstep is deterministic, so bit for bit dofc simulate's.
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "netns" / "trajectory.csv"), Csv(Dir("sim.csv"))), 1e-12);
  // And the recorder, in its own namespace, recorded every plant state.
  EXPECT_EQ(report["recording"]["topics"]["dofc/plant_state"]["messages"], 301)
      << report["recording"];
  ExpectCleanedUp(run);
}

TEST_F(NetnsTest, SecureRunAcrossNamespacesIsTheLoopbackLoopToo) {
  const auto init = RunDofc({"security", "init", Dir("sec"), "--stations", "2,9"});
  ASSERT_EQ(init.exit_code, 0) << init;
  const std::string sc =
      Scenario("ex21", std::string(dofc::testing::kEx21Scenario) +
                           "run { mode: LOCKSTEP rate_hz: 100 duration_s: 2 }\n");
  const auto r = RunDofc(
      {"testbed", "run", sc, "--out", Dir("run"), "--hosts", "netns", "--secure", Dir("sec"), "-q"},
      std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  EXPECT_TRUE(report["secure"].get<bool>());
  EXPECT_EQ(report["hosts"]["mode"], "netns");
  EXPECT_GE(report["security"]["participants"]["matched"].get<int>(), 4) << report["security"];
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "run" / "trajectory.csv"), Csv(Dir("sim.csv"))), 1e-12);
  ExpectCleanedUp(Read(dir_ / "run" / "run.json"));
}

TEST_F(NetnsTest, CutLinkEngagesDegradedModeAndThePairRejoins) {
  // Three pairs, realtime; sa-5's link to the bridge is down from 2 s to 5 s. The coordinator
  // sees sa-5's liveliness go, switches to the survivors' design (epoch 2); when the link is
  // back the same sa-5 process is heard again and the original design returns (epoch 3).
  const std::string sc = Scenario(
      "cut",
      std::string(dofc::testing::kThreePairScenario) +
          "run { mode: REALTIME rate_hz: 100 duration_s: 9 }\n"
          "network { link_cut { node: \"sa-5\" start_s: 2 end_s: 5 } }\n"
          "recording { disabled: true }\n");  // also: a netns run without the recorder's host
  const auto r = RunDofc({"testbed", "run", sc, "--out", Dir("cut"), "--hosts", "netns", "-q"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "cut" / "report.json");
  ASSERT_EQ(report["faults"].size(), 2u) << report["faults"].dump(2);
  EXPECT_EQ(report["faults"][0]["event"], "link_down");
  EXPECT_EQ(report["faults"][1]["event"], "link_up");
  EXPECT_TRUE(report["faults"][0]["ok"].get<bool>());
  const int64_t cut_step = report["faults"][0]["step"];
  const int64_t back_step = report["faults"][1]["step"];
  const json& epochs = report["epochs"];
  ASSERT_GE(epochs.size(), 3u) << epochs.dump(2);
  EXPECT_EQ(epochs[1]["stations"], json({2, 9}));
  EXPECT_THAT(epochs[1]["reason"].get<std::string>(), HasSubstr("pairs down: 5"));
  EXPECT_EQ(epochs[2]["stations"], json({2, 5, 9}));
  const int64_t switched = epochs[1]["activation_step"];
  EXPECT_GT(switched, cut_step);
  EXPECT_LE(switched - cut_step, 150);
  EXPECT_GT(epochs[2]["activation_step"].get<int64_t>(), back_step);
  // The same sa-5 process rode it out: one sa-5, exited normally at the end.
  EXPECT_EQ(ExitCodes(report, "sa-5"), std::vector<int>{0});
  ExpectDecaysThrough(dir_ / "cut", cut_step, switched, back_step);
  ExpectCleanedUp(Read(dir_ / "cut" / "run.json"));
}

TEST_F(NetnsTest, LinkCutsNeedNamespacesAndNamesOfTheRun) {
  const std::string base = std::string(dofc::testing::kEx21Scenario) +
                           "run { mode: REALTIME rate_hz: 100 duration_s: 3 }\n";
  const std::string loop =
      Scenario("loop", base + "network { link_cut { node: \"sa-9\" start_s: 1 end_s: 2 } }\n");
  const auto r = RunDofc({"testbed", "run", loop, "--out", Dir("loop"), "-q"});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr("needs 'dofc testbed run --hosts netns'"));
  const std::string bad =
      Scenario("bad", base + "network { link_cut { node: \"sa-4\" start_s: 1 end_s: 2 } }\n");
  const auto b = RunDofc({"testbed", "run", bad, "--out", Dir("bad"), "--hosts", "netns", "-q"});
  EXPECT_EQ(b.exit_code, 2) << b;
  EXPECT_THAT(b.err, HasSubstr("no pair at station 4"));
  const std::string order =
      Scenario("order", base + "network { link_cut { node: \"sa-9\" start_s: 2 end_s: 1 } }\n");
  const auto o = RunDofc({"testbed", "run", order, "--out", Dir("order"), "--hosts", "netns"});
  EXPECT_EQ(o.exit_code, 2) << o;
  EXPECT_THAT(o.err, HasSubstr("expected 0 <= start_s < end_s"));
}

}  // namespace
