// The scenario's network section: what it builds, and every kind of bad entry refused with the
// file, line and reason before anything is launched.
#include "scenario/network_loader.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <initializer_list>
#include <string>

#include "model/input_error.hpp"

namespace dofc::scenario {
namespace {

using ::testing::HasSubstr;

std::string Lines(std::initializer_list<const char*> lines) {
  std::string text;
  for (const char* line : lines) {
    text += line;
    text += '\n';
  }
  return text;
}

NetworkScenario Load(const std::string& text, double duration_s = 10.0) {
  const LoadedScenario s = ParseScenario(text, "net.pbtxt", ".");
  return LoadNetwork(s, {2, 9}, /*realtime=*/false, 100.0, duration_s);
}

std::string Error(const std::string& text) {
  try {
    Load(text);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(NetworkLoader, BuildsRulesPartitionsAndCrashes) {
  const NetworkScenario n = Load(Lines({
      "network {",                                                   // 1
      "  seed: 7",                                                   // 2
      "  rule { delay_ms: 150 }",                                    // 3
      "  rule { from: \"sa-2\" to: \"sa-9\" loss: 0.2 }",            // 4
      "  rule { to: \"plant\" burst_loss { p_good_to_bad: 0.1 p_bad_to_good: 0.5 } }",
      "  rule { from: \"plant\" jitter { distribution: PARETO scale_ms: 2 shape: 1.5 } }",
      "  partition { nodes: [\"sa-9\"] start_s: 1 end_s: 2 }",
      "  crash { node: \"sa-2\" at_s: 3 restart_s: 6 }",
      "  max_data_age_ms: 250",
      "}",
  }));
  EXPECT_EQ(n.plan.seed, 7u);
  ASSERT_EQ(n.plan.rules.size(), 4u);
  EXPECT_EQ(n.plan.rules[0].delay_ms, 150);
  EXPECT_TRUE(n.plan.rules[0].from.empty() && n.plan.rules[0].to.empty());
  EXPECT_EQ(n.plan.rules[1].origin, "net.pbtxt:4");
  EXPECT_EQ(n.plan.rules[1].loss, 0.2);
  EXPECT_TRUE(n.plan.rules[2].burst.enabled);
  EXPECT_EQ(n.plan.rules[2].burst.loss_bad, 1.0);  // default
  EXPECT_EQ(n.plan.rules[3].jitter.kind, transport::JitterSpec::Kind::kPareto);
  ASSERT_EQ(n.plan.partitions.size(), 1u);
  ASSERT_EQ(n.crashes.size(), 1u);
  EXPECT_EQ(*n.crashes[0].restart_s, 6.0);
  EXPECT_DOUBLE_EQ(n.max_data_age_s, 0.25);
  EXPECT_DOUBLE_EQ(n.plan.period_s, 0.01);
}

TEST(NetworkLoader, BuildsLinkCuts) {
  const NetworkScenario n = Load(Lines({
      "network {",
      "  link_cut { node: \"sa-9\" start_s: 2 end_s: 5 }",
      "  link_cut { node: \"plant\" start_s: 6 end_s: 7 }",
      "}",
  }));
  ASSERT_EQ(n.link_cuts.size(), 2u);
  EXPECT_EQ(n.link_cuts[0].node, "sa-9");
  EXPECT_EQ(n.link_cuts[0].start_s, 2.0);
  EXPECT_EQ(n.link_cuts[0].end_s, 5.0);
  EXPECT_EQ(n.link_cuts[0].origin, "net.pbtxt:2");
  EXPECT_EQ(n.link_cuts[1].node, "plant");
}

TEST(NetworkLoader, RefusesBadEntriesWithFileLineAndReason) {
  EXPECT_THAT(Error(Lines({"network {", "  rule { to: \"sa-5\" delay_ms: 1 }", "}"})),
              HasSubstr("net.pbtxt:2: network.rule[0].to = \"sa-5\": no pair at station 5 in "
                        "this run (stations 2, 9)"));
  EXPECT_THAT(Error(Lines({"network {", "  rule { from: \"antenna\" }", "}"})),
              HasSubstr("net.pbtxt:2: network.rule[0].from = \"antenna\" is not a node name"));
  EXPECT_THAT(Error(Lines({"network {", "", "  rule { delay_ms: -5 }", "}"})),
              HasSubstr("net.pbtxt:3: network.rule[0].delay_ms = -5: expected a finite value >= 0 ms"));
  EXPECT_THAT(Error(Lines({"network {", "  rule { loss: 1.2 }", "}"})),
              HasSubstr("net.pbtxt:2: network.rule: loss = 1.2, expected a probability in [0, 1]"));
  EXPECT_THAT(Error(Lines({"network {", "  rule { to: \"plant\" delay_ms: 10 end_s: 5 }",
                           "  rule { to: \"plant\" delay_ms: 30 start_s: 2 }", "}"})),
              HasSubstr("net.pbtxt:3: network.rule: contradicts the rule at net.pbtxt:2"));
  EXPECT_THAT(Error(Lines({"network {", "  crash { node: \"plant\" at_s: 1 }", "}"})),
              HasSubstr("net.pbtxt:2: network.crash[0].node = \"plant\""));
  EXPECT_THAT(Error(Lines({"network {", "  crash { node: \"sa-2\" at_s: 11 }", "}"})),
              HasSubstr("network.crash[0].at_s = 11, expected a run time in [0, 10) s"));
  EXPECT_THAT(Error(Lines({"network {", "  crash { node: \"sa-2\" at_s: 2 restart_s: 1 }", "}"})),
              HasSubstr("restart_s = 1, expected a finite time later than at_s = 2"));
  EXPECT_THAT(Error(Lines({"network {", "  crash { node: \"sa-2\" at_s: 2 restart_s: 5 }",
                           "  crash { node: \"sa-2\" at_s: 4 }", "}"})),
              HasSubstr("net.pbtxt:3: network.crash[1] crashes sa-2 at 4 s while it is still "
                        "down from the crash at net.pbtxt:2"));
  EXPECT_THAT(Error(Lines({"network {", "  partition { nodes: [\"sa-2\"] start_s: 1 end_s: 3 }",
                           "  partition { nodes: [\"sa-2\", \"sa-9\"] start_s: 2 end_s: 4 }",
                           "}"})),
              HasSubstr("node \"sa-2\" is in two different partitions over overlapping windows"));
  EXPECT_THAT(Error(Lines({"network {", "  link_cut { node: \"sa-4\" start_s: 1 end_s: 2 }", "}"})),
              HasSubstr("net.pbtxt:2: network.link_cut[0].node = \"sa-4\": no pair at station 4"));
  EXPECT_THAT(Error(Lines({"network {", "  link_cut { node: \"sa-2\" start_s: 3 end_s: 2 }", "}"})),
              HasSubstr("network.link_cut[0] = [3, 2) s, expected 0 <= start_s < end_s <= 10"));
  EXPECT_THAT(Error(Lines({"network {", "  link_cut { node: \"sa-2\" start_s: 1 end_s: 3 }",
                           "  link_cut { node: \"sa-2\" start_s: 2 end_s: 4 }", "}"})),
              HasSubstr("net.pbtxt:3: network.link_cut[1] cuts sa-2's link during its cut at "
                        "net.pbtxt:2"));
  EXPECT_THAT(Error(Lines({"network {", "  xmit_loss: 1", "}"})),
              HasSubstr("net.pbtxt:2: network.xmit_loss = 1, expected a fraction in [0, 1)"));
}

// Accepted, then a crash in the report step: delays and jitters must be finite and fit the run.
TEST(NetworkLoader, DelaysAndJittersMustBeFiniteAndWithinTheRun) {
  EXPECT_EQ(Error(Lines({"network {", "  rule { delay_ms: 1e308 }", "}"})),
            "net.pbtxt:2: network.rule[0].delay_ms = 1e+308: expected a delay no longer than the "
            "run (10000 ms); a delay longer than the run delivers nothing; use loss: 1 to cut a "
            "link");
  EXPECT_EQ(Error(Lines({"network {", "  rule { delay_ms: 10001 }", "}"})),
            "net.pbtxt:2: network.rule[0].delay_ms = 10001: expected a delay no longer than the "
            "run (10000 ms); a delay longer than the run delivers nothing; use loss: 1 to cut a "
            "link");
  EXPECT_THAT(Error(Lines({"network {", "  rule { delay_ms: nan }", "}"})),
              HasSubstr("net.pbtxt:2: network.rule[0].delay_ms = nan: expected a finite value"));
  EXPECT_EQ(Error(Lines({"network {", "  rule { delay_ms: 1 }",
                         "  rule { to: \"plant\" jitter { distribution: UNIFORM scale_ms: 1e308 } "
                         "}",
                         "}"})),
            "net.pbtxt:3: network.rule[1].jitter.scale_ms = 1e+308: expected a finite value in "
            "(0, 10000] ms");
  EXPECT_EQ(Error(Lines({"network {",
                         "  rule { jitter { distribution: PARETO scale_ms: 2 shape: 1e-300 } }",
                         "}"})),
            "net.pbtxt:2: network.rule[0].jitter.shape = 1e-300: expected a finite Pareto tail "
            "index >= 1; below it the mean delay is infinite and most samples would be held "
            "beyond the run (use loss for samples that never arrive)");
  EXPECT_THAT(Error(Lines({"network {", "  rule { loss: 0.1 start_s: inf }", "}"})),
              HasSubstr("net.pbtxt:2: network.rule[0].start_s = inf: expected a finite value"));
  EXPECT_THAT(
      Error(Lines({"network {", "  crash { node: \"sa-2\" at_s: 1 restart_s: inf }", "}"})),
      HasSubstr("net.pbtxt:2: network.crash[0].restart_s = inf, expected a finite time later"));
  EXPECT_EQ(Error(Lines({"network {", "  rule { delay_ms: 150 }",
                         "  rule { to: \"plant\" jitter { distribution: PARETO scale_ms: 2 shape: "
                         "1.5 } }",
                         "}"})),
            "(accepted)");
}

}  // namespace
}  // namespace dofc::scenario
