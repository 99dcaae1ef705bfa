// Communication-aware DOFC on the testbed (issue 16): each pair subscribes only to its
// neighbours' measurements in the design's communication graph, so a step costs two messages
// per edge; the loop is still the offline loop bit for bit.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::RunDofc;
using nlohmann::json;

class CommunicationTest : public dofc::testing::TestbedFixture {
 protected:
  // A 48-mass chain with 16 pairs, at DOFs 2, 5, ..., 47, designed for `spec`.
  std::string Chain16(const std::string& spec, int duration_s,
                      const std::string& initial = "modal_displacement: [1.0, 0.5, 0.25]") const {
    std::string stations;
    std::string damping;
    for (int k = 0; k < 16; ++k) {
      stations += (k ? ", " : "") + std::to_string(2 + 3 * k);
      damping += k ? ", 0.02" : "0.02";
    }
    const fs::path p = dir_ / "chain16.pbtxt";
    std::ofstream(p) << "name: \"chain16\"\n"
                        "structure {\n"
                        "  chain { dof: 48 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
                        "  modal_damping: 0.005\n"
                        "}\n"
                        "pairs { stations: ["
                     << stations
                     << "] }\n"
                        "design { added_damping: ["
                     << damping << "] communication: \"" << spec
                     << "\" }\n"
                        "initial { "
                     << initial
                     << " }\n"
                        "run { mode: LOCKSTEP rate_hz: 100 duration_s: "
                     << duration_s << " }\n";
    return p.string();
  }
};

TEST_F(CommunicationTest, Neighbors1On16PairsIsTheOfflineLoopWithTwoMessagesPerEdge) {
  const std::string sc = Chain16("neighbors:1", 2);
  const auto r = RunDofc({"testbed", "run", sc, "--out", Dir("run")}, std::chrono::seconds(300));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  const json& c = report["loop"]["communication"];
  EXPECT_EQ(c["spec"], "neighbors:1");
  // neighbors:1 on a chain with equally spaced pairs: each pair with the next one.
  ASSERT_EQ(c["edges"].size(), 15u) << c.dump();
  EXPECT_EQ(c["messages_per_step"], 30);
  // What flowed: every pair took each neighbour's measurement once per step, and nothing else.
  EXPECT_EQ(report["loop"]["steps"], 200);
  EXPECT_EQ(report["loop"]["measurement_messages_per_step"], 30.0) << report["loop"].dump();
  // Every pair's subscriptions are its neighbours in the graph, and matched them.
  std::map<int, std::set<int>> neighbours;
  for (const auto& e : c["edges"]) {
    neighbours[e[0].get<int>()].insert(e[1].get<int>());
    neighbours[e[1].get<int>()].insert(e[0].get<int>());
  }
  ASSERT_EQ(report["network"]["pairs"].size(), 16u);
  for (int k = 0; k < 16; ++k) {
    const int st = 2 + 3 * k;
    const json sa = Read(dir_ / "run" / ("sa-" + std::to_string(st) + ".json"));
    const auto listens = sa["listens_to"].get<std::vector<int>>();
    EXPECT_EQ(std::set<int>(listens.begin(), listens.end()), neighbours[st]) << "sa-" << st;
    EXPECT_EQ(sa["peer_writers_matched"], neighbours[st].size()) << "sa-" << st;
    EXPECT_EQ(sa["rows_needing_unheard_stations"], 0) << "sa-" << st;
  }
  // The same loop offline, to rounding (the design is the same sparse C1).
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "run" / "trajectory.csv"), Csv(Dir("sim.csv"))), 1e-12);
}

// A lockstep run is the offline loop, so its true damping is the prediction. With 16 pairs
// every mode excited (the thesis' step), the identified loop (96 states) fits the record to
// rounding yet its poles are wrong (mode 1: -0.019 for 0.025 before this check); a measured
// value must agree with the prediction within its stated uncertainty, or be null with a note.
TEST_F(CommunicationTest, SixteenPairsMeasuredDampingIsThePredictionWithinItsUncertainty) {
  const std::string sc = Chain16("full", 10, "thesis_step: true");
  const auto r =
      RunDofc({"testbed", "run", sc, "--out", Dir("run"), "--quiet"}, std::chrono::seconds(300));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  ASSERT_EQ(report["loop"]["missing"], 0) << "not the offline loop: " << report["loop"].dump();
  ASSERT_EQ(report["modes"].size(), 16u);
  int measured = 0;
  for (const auto& m : report["modes"]) {
    const double predicted = m["predicted_damping_ratio"];
    if (m["measured_damping_ratio"].is_null()) {
      EXPECT_THAT(m["measured_note"].get<std::string>(), ::testing::HasSubstr("not determined"))
          << m.dump();
      continue;
    }
    ++measured;
    ASSERT_TRUE(m["measured_uncertainty"].is_number()) << m.dump();
    const double got = m["measured_damping_ratio"], u = m["measured_uncertainty"];
    EXPECT_LE(u, 0.3 * got) << m.dump();
    EXPECT_NEAR(got, predicted, 2.0 * u + 1e-4) << m.dump();
  }
  EXPECT_GE(measured, 12) << report["modes"].dump(1);
}

// Decentralised pairs listen to nobody: no measurement flows, the command is the own term.
TEST_F(CommunicationTest, DecentralizedPairsExchangeNothing) {
  const std::string sc = Chain16("decentralized", 1);
  const auto r = RunDofc({"testbed", "run", sc, "--out", Dir("run")}, std::chrono::seconds(300));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  EXPECT_EQ(report["loop"]["communication"]["messages_per_step"], 0);
  EXPECT_EQ(report["loop"]["measurement_messages_per_step"], 0.0);
  const json sa = Read(dir_ / "run" / "sa-2.json");
  EXPECT_EQ(sa["listens_to"], json::array());
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "run" / "trajectory.csv"), Csv(Dir("sim.csv"))), 1e-12);
}

}  // namespace
