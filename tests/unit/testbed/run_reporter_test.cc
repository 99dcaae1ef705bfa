// The launcher's report decisions: which node exits fail a run, when the plant left nothing to
// report from, the verdict's exit code and the fault windows; no processes, no DDS.
#include "testbed/run_reporter.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "design/design_command.hpp"

namespace dofc::nodes {
namespace {

using nlohmann::json;
using Child = ProcessGroup::Child;

std::vector<std::string> Names(const std::vector<Child>& c) {
  std::vector<std::string> n;
  for (const auto& x : c) n.push_back(x.name + ":" + std::to_string(x.pid));
  return n;
}

TEST(UnplannedDeaths, LeavesOutPlannedCrashesStoppedNodesAndCleanExits) {
  const std::vector<Child> children{{"coordinator", 10, 0}, {"sa-2", 11, 137}, {"sa-2", 21, 1},
                                    {"sa-9", 12, 1},        {"plant", 13, 4},  {"sa-5", 14, 143},
                                    {"sa-7", 15, -1}};
  // One crash of sa-2 sent (its first process), one planned but not sent (sa-9).
  const json crashes = json::array({{{"event", "crash"}, {"node", "sa-2"}, {"sent", true}},
                                    {{"event", "restart"}, {"node", "sa-2"}, {"sent", true}},
                                    {{"event", "crash"}, {"node", "sa-9"}, {"sent", false}}});
  const std::vector<pid_t> stopped{14};  // stopped by the launcher after the run
  EXPECT_EQ(Names(UnplannedDeaths(children, crashes, stopped)),
            (std::vector<std::string>{"sa-2:21", "sa-9:12", "plant:13"}));
  EXPECT_EQ(Names(UnplannedDeaths(children, json::array(), {})),
            (std::vector<std::string>{"sa-2:11", "sa-2:21", "sa-9:12", "plant:13", "sa-5:14"}));
}

TEST(UnplannedFailures, NotThePlantsOwnStopAndNothingOfAnInterruptedRun) {
  const std::vector<Child> deaths{{"plant", 13, kExitInterlocked}, {"sa-9", 12, 1}};
  EXPECT_EQ(Names(UnplannedFailures(deaths, false, false)), (std::vector<std::string>{"sa-9:12"}));
  EXPECT_TRUE(UnplannedFailures(deaths, true, false).empty());
  // The plant's failure is one, unless a full disk stopped it.
  const std::vector<Child> plant{{"plant", 13, 1}};
  EXPECT_EQ(Names(UnplannedFailures(plant, false, false)), (std::vector<std::string>{"plant:13"}));
  EXPECT_TRUE(UnplannedFailures(plant, false, true).empty());
}

TEST(PlantFailedWithoutOutputs, NoOutputsOrAnExitOtherThanOkOrInterlocked) {
  EXPECT_TRUE(PlantFailedWithoutOutputs(false, false, false, kExitOk));
  EXPECT_TRUE(PlantFailedWithoutOutputs(false, true, true, kExitOk));
  EXPECT_FALSE(PlantFailedWithoutOutputs(true, false, false, kExitOk));
  EXPECT_FALSE(PlantFailedWithoutOutputs(true, false, false, kExitInterlocked));
  EXPECT_TRUE(PlantFailedWithoutOutputs(true, false, false, kExitFailure));
  EXPECT_TRUE(PlantFailedWithoutOutputs(true, false, false, kExitSigint));
  // Interrupted or stopped by a full disk: whatever it exited with, its outputs are reported.
  EXPECT_FALSE(PlantFailedWithoutOutputs(true, true, false, kExitSigterm));
  EXPECT_FALSE(PlantFailedWithoutOutputs(true, false, true, kExitFailure));
}

TEST(VerdictExitCode, FullDiskThenInterruptionThenDivergence) {
  EXPECT_EQ(VerdictExitCode(false, false, "decaying", kExitSigint), kExitOk);
  EXPECT_EQ(VerdictExitCode(false, false, "at_rest", kExitSigint), kExitOk);
  EXPECT_EQ(VerdictExitCode(false, false, "not_decaying", kExitSigint), kExitOk);
  EXPECT_EQ(VerdictExitCode(false, false, "diverged", kExitSigint), kExitInterlocked);
  EXPECT_EQ(VerdictExitCode(false, false, "interlocked", kExitSigint), kExitInterlocked);
  EXPECT_EQ(VerdictExitCode(false, false, "interrupted", kExitSigterm), kExitSigterm);
  EXPECT_EQ(VerdictExitCode(false, true, "diverged", kExitSigint), kExitSigint);
  EXPECT_EQ(VerdictExitCode(true, true, "interrupted", kExitSigint), kExitFailure);
}

TEST(FaultWindows, RulesLimitedInTimeAndEveryPartition) {
  transport::FaultPlan plan;
  transport::LinkRule always;
  always.origin = "faults.json:3";
  plan.rules.push_back(always);
  transport::LinkRule later = always;
  later.origin = "faults.json:7";
  later.start_s = 2.0;
  plan.rules.push_back(later);
  transport::LinkRule window = always;
  window.origin = "faults.json:9";
  window.end_s = 4.5;
  plan.rules.push_back(window);
  transport::PartitionSpec cut;
  cut.nodes = {"sa-2", "sa-9"};
  cut.start_s = 1.0;
  cut.end_s = 3.0;
  plan.partitions.push_back(cut);
  EXPECT_EQ(FaultWindows(plan),
            json::parse(R"([{"what": "rule faults.json:7", "start_s": 2.0, "end_s": null},
                            {"what": "rule faults.json:9", "start_s": 0.0, "end_s": 4.5},
                            {"what": "partition sa-2,sa-9", "start_s": 1.0, "end_s": 3.0}])"));
  EXPECT_EQ(FaultWindows(transport::FaultPlan{}), json::array());
}

}  // namespace
}  // namespace dofc::nodes
