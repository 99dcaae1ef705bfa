// The nodes' summaries (plant.json, sa-<station>.json, coordinator.json) as typed structs:
// their JSON layout is the one users and tests read, they survive a round trip, and a damaged
// file is refused with a message naming the file, the key and what was expected.
#include "testbed/node_summaries.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::EndsWith;
using ::testing::StartsWith;

class NodeSummariesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/dofc-summaries-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  // The message of the SummaryError `read` throws ("" if none).
  template <typename Read>
  static std::string ErrorOf(Read read) {
    try {
      read();
    } catch (const SummaryError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

PlantSummary SomePlant() {
  PlantSummary s;
  s.mode = "realtime";
  s.rate_hz = 200.0;
  s.steps = 3000;
  s.interrupted = false;
  s.stop_reason = "disk full";
  s.trajectory = {.path = "trajectory.csv",
                  .status = "capped",
                  .rows = 120,
                  .bytes = 4096,
                  .last_step = 119,
                  .max_bytes = 4096,
                  .stalls = 2,
                  .error = "size cap reached"};
  s.commands.latency_us = {{"p50", 101.5}, {"p99", 300.25}, {"samples", 6000}};
  s.commands.late_latency_us = {{"p50", nullptr}, {"samples", 0}};
  s.commands.latency_histogram_us = {{"edges", json::array()}, {"counts", json::array()}};
  s.commands.late = 3;
  s.commands.missing = 1;
  s.commands.held = 2;
  s.commands.stale = 4;
  s.commands.too_old = 5;
  s.commands.untimed_commands = 6;
  s.commands.command_age_steps_histogram = {5990, 10};
  s.commands.epochs = {{.epoch = 1, .first_step = 0, .all_pairs_step = 0},
                       {.epoch = 2, .first_step = 1500, .all_pairs_step = std::nullopt}};
  s.commands.events = {{.step = 700, .station = 2, .event = "watchdog_zero"}};
  s.write_failures = 7;
  s.interlock = {.tripped = true,
                 .kind = "energy",
                 .reason = "energy 131.3 > 100 x E(0) = 100 at step 512",
                 .step = 512,
                 .pair = std::nullopt,
                 .initial_energy = 1.0,
                 .max_energy_ratio = 100.0,
                 .max_force = std::nullopt,
                 .action = "actuators zeroed and the run stopped at the trip"};
  s.saturated = 8;
  s.overruns = 9;
  s.schedule = ScheduleSummary{.policy = "re-anchor",
                               .overruns = 9,
                               .after_deadline = 12,
                               .slips = 9,
                               .slipped_ms = 41.5,
                               .max_behind_ms = 7.25};
  s.unconverged_steps = 0;
  s.integrator = "exact_zoh";
  s.plant_threads = 2;
  s.helper_share = 0.44;
  s.reaction = "listener";
  s.realtime_priority = 40;
  s.watchdog_s = 0.5;
  s.max_age_steps = 100;
  s.injection = nullptr;
  s.dds_sample_lost = 11;
  s.command_authority = {{"rejected", 0}};
  s.refused = {{"dofc/command", {{"not_finite", 2}}}};
  s.refused_writers = json::array();
  s.validation = {.max_force_n = 1e6, .command_step_window = {.behind = 100, .ahead = 0}};
  s.secure = false;
  s.security = {{"enabled", false}};
  s.dds_sample_rejected = 0;
  return s;
}

PairSummary SomePair() {
  PairSummary s;
  s.name = "sa-3";
  s.counts = {.commands = 2000,
              .silent_cycles = 1,
              .terms = {.fresh = 3990, .held = 8, .left_out = 2},
              .term_age_steps_histogram = {3990, 8},
              .max_age_steps = 100,
              .epoch = 1};
  s.write_failures = 0;
  s.listens_to = std::vector<int>{1, 5};
  s.peer_writers_matched = 2;
  s.measurement_samples = 4000;
  s.rows_needing_unheard_stations = 0;
  s.dds_sample_lost = 0;
  s.refused = json::object();
  s.refused_writers = json::array();
  s.injection = nullptr;
  return s;
}

std::set<std::string> KeysOf(const json& j) {
  std::set<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.insert(k);
  return keys;
}

TEST_F(NodeSummariesTest, PlantJsonKeepsItsKeys) {
  // The layout plant.json has always had (tests/integration and users read it).
  const json j = SomePlant();
  EXPECT_EQ(KeysOf(j), (std::set<std::string>{"command_age_steps_histogram",
                                              "command_authority",
                                              "dds_sample_lost",
                                              "dds_sample_rejected",
                                              "epochs",
                                              "events",
                                              "held",
                                              "helper_share",
                                              "injection",
                                              "integrator",
                                              "interlock",
                                              "interrupted",
                                              "late",
                                              "late_latency_us",
                                              "latency_histogram_us",
                                              "latency_us",
                                              "max_age_steps",
                                              "missing",
                                              "mode",
                                              "overruns",
                                              "plant_threads",
                                              "rate_hz",
                                              "reaction",
                                              "realtime_priority",
                                              "refused",
                                              "refused_writers",
                                              "saturated",
                                              "schedule",
                                              "secure",
                                              "security",
                                              "stale",
                                              "steps",
                                              "stop_reason",
                                              "too_old",
                                              "trajectory",
                                              "unconverged_steps",
                                              "untimed_commands",
                                              "validation",
                                              "watchdog_s",
                                              "write_failures"}));
  EXPECT_EQ(KeysOf(j["interlock"]),
            (std::set<std::string>{"tripped", "kind", "reason", "step", "pair", "initial_energy",
                                   "max_energy_ratio", "max_force", "action"}));
  EXPECT_EQ(KeysOf(j["trajectory"]),
            (std::set<std::string>{"path", "status", "rows", "bytes", "last_step", "max_bytes",
                                   "stalls", "error"}));
  EXPECT_EQ(j["validation"]["command_step_window"], json({{"behind", 100}, {"ahead", 0}}));
  EXPECT_EQ(KeysOf(j["schedule"]), (std::set<std::string>{"policy", "overruns", "after_deadline",
                                                          "slips", "slipped_ms", "max_behind_ms"}));
  EXPECT_EQ(j["epochs"][1],
            json({{"epoch", 2}, {"first_step", 1500}, {"all_pairs_step", nullptr}}));
  EXPECT_EQ(j["events"][0], json({{"step", 700}, {"station", 2}, {"event", "watchdog_zero"}}));
  EXPECT_TRUE(j["interlock"]["pair"].is_null());
  EXPECT_TRUE(j["interlock"]["max_force"].is_null());
}

TEST_F(NodeSummariesTest, PlantSummaryRoundTripsThroughItsFile) {
  const PlantSummary s = SomePlant();
  EXPECT_EQ(json(s).get<PlantSummary>(), s);
  WriteSummary(dir_ / "plant.json", s);
  EXPECT_EQ(ReadPlantSummary(dir_ / "plant.json"), s);
  // Nulls where nothing happened.
  PlantSummary quiet = s;
  quiet.stop_reason.reset();
  quiet.trajectory.max_bytes.reset();
  quiet.trajectory.error.reset();
  quiet.interlock = InterlockSummary{};
  quiet.interlock.initial_energy = 2.5;
  quiet.interlock.max_energy_ratio = 100.0;
  quiet.interlock.max_force = 50.0;
  quiet.realtime_priority.reset();
  quiet.schedule.reset();  // lockstep
  WriteSummary(dir_ / "plant.json", quiet);
  EXPECT_EQ(ReadPlantSummary(dir_ / "plant.json"), quiet);
  EXPECT_TRUE(json(quiet)["stop_reason"].is_null());
  EXPECT_TRUE(json(quiet)["schedule"].is_null());
}

TEST_F(NodeSummariesTest, APlantJsonWithAKeyOfTheWrongTypeIsRefusedNamingFileAndKey) {
  json j = SomePlant();
  j["steps"] = "3000";
  const fs::path f = Write("plant.json", j.dump(2));
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(f); }),
            f.string() +
                ": key `steps`: got string, expected unsigned integer; the plant node wrote a "
                "damaged summary — see plant.log");
  j["steps"] = -1;
  Write("plant.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(f); }),
            f.string() +
                ": key `steps`: got negative integer, expected unsigned integer; the plant node "
                "wrote a damaged summary — see plant.log");
}

TEST_F(NodeSummariesTest, APlantJsonWithAKeyMissingIsRefusedNamingTheNestedKey) {
  json j = SomePlant();
  j["interlock"].erase("step");
  const fs::path f = Write("plant.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(f); }),
            f.string() +
                ": key `interlock.step`: missing, expected integer or null; the plant node wrote a "
                "damaged summary — see plant.log");
  j = SomePlant();
  j["epochs"][1]["first_step"] = 1.5;
  Write("plant.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(f); }),
            f.string() +
                ": key `epochs[1].first_step`: got floating-point number, expected integer; the "
                "plant node wrote a damaged summary — see plant.log");
  j = SomePlant();
  j.erase("late");  // a key of the collector's, at the top level
  Write("plant.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(f); }),
            f.string() +
                ": key `late`: missing, expected integer; the plant node wrote a damaged summary "
                "— see plant.log");
  j = SomePlant();
  j["interlock"]["reason"] = 3;
  Write("plant.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(f); }),
            f.string() +
                ": key `interlock.reason`: got unsigned integer, expected string or null; the "
                "plant node wrote a damaged summary — see plant.log");
}

TEST_F(NodeSummariesTest, APlantJsonThatIsNotJsonOrNotThereIsRefused) {
  json j = SomePlant();
  const std::string text = j.dump(2);
  const fs::path f = Write("plant.json", text.substr(0, text.size() / 2));  // cut short
  const std::string cut = ErrorOf([&] { ReadPlantSummary(f); });
  EXPECT_THAT(cut, StartsWith(f.string() + ": not JSON: parse error at line "));
  EXPECT_THAT(cut, EndsWith("; the plant node wrote a damaged summary — see plant.log"));
  Write("plant.json", "[1, 2]");
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(f); }),
            f.string() +
                ": got array, expected object; the plant node wrote a damaged summary — see "
                "plant.log");
  EXPECT_EQ(ErrorOf([&] { ReadPlantSummary(dir_ / "none.json"); }),
            (dir_ / "none.json").string() +
                ": cannot be read (No such file or directory); the plant node wrote no summary — "
                "see plant.log");
}

TEST_F(NodeSummariesTest, PairSummaryRoundTripsAndKeepsItsKeys) {
  PairSummary s = SomePair();
  const json j = s;
  EXPECT_EQ(KeysOf(j),
            (std::set<std::string>{"commands", "silent_cycles", "terms", "term_age_steps_histogram",
                                   "max_age_steps", "epoch", "name", "write_failures", "listens_to",
                                   "peer_writers_matched", "measurement_samples",
                                   "rows_needing_unheard_stations", "dds_sample_lost", "refused",
                                   "refused_writers", "injection"}));
  EXPECT_EQ(j["listens_to"], json({1, 5}));
  EXPECT_EQ(j["terms"], json({{"fresh", 3990}, {"held", 8}, {"left_out", 2}}));
  WriteSummary(dir_ / "sa-3.json", j);
  EXPECT_EQ(ReadPairSummary(dir_ / "sa-3.json"), s);
  s.listens_to.reset();  // every peer: "all"
  EXPECT_EQ(json(s)["listens_to"], "all");
  EXPECT_EQ(json(s).get<PairSummary>(), s);
}

TEST_F(NodeSummariesTest, ADamagedPairSummaryNamesThePairsLog) {
  json j = SomePair();
  j["terms"]["fresh"] = nullptr;
  const fs::path f = Write("sa-3.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPairSummary(f); }),
            f.string() +
                ": key `terms.fresh`: got null, expected integer; the sa-3 node wrote a damaged "
                "summary — see sa-3.log");
  j = SomePair();
  j["listens_to"] = "some";
  Write("sa-3.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPairSummary(f); }),
            f.string() +
                ": key `listens_to`: got string, expected \"all\" or array of integer; the sa-3 "
                "node wrote a damaged summary — see sa-3.log");
  j["listens_to"] = {1, "two"};
  Write("sa-3.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadPairSummary(f); }),
            f.string() +
                ": key `listens_to[1]`: got string, expected integer; the sa-3 node wrote a "
                "damaged summary — see sa-3.log");
}

TEST_F(NodeSummariesTest, CoordinatorSummaryRoundTrips) {
  CoordinatorSummary s;
  s.epochs = {{.epoch = 1,
               .stations = {1, 2},
               .activation_step = 0,
               .reason = "initial design",
               .method = "theorem_2_1",
               .certified = true,
               .design_ms = 1.25,
               .published_wall_ns = 1766530000000000000}};
  s.detections = {
      {.node = "sa-2", .event = "liveliness_lost", .plant_step = 812, .wall_ns = 1766530001}};
  s.contingencies_precomputed = 2;
  s.refused = json::object();
  s.refused_writers = json::array();
  s.contingencies_ms = 3.5;
  s.status_lease_s = 0.3;
  WriteSummary(dir_ / "coordinator.json", s);
  EXPECT_EQ(ReadCoordinatorSummary(dir_ / "coordinator.json"), s);
  json j = s;
  j["epochs"][0]["stations"] = {1, 2.5};
  const fs::path f = Write("coordinator.json", j.dump());
  EXPECT_EQ(ErrorOf([&] { ReadCoordinatorSummary(f); }),
            f.string() +
                ": key `epochs[0].stations[1]`: got floating-point number, expected integer; the "
                "coordinator node wrote a damaged summary — see coordinator.log");
}

}  // namespace
}  // namespace dofc::nodes
