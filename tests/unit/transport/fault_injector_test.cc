// The fault injector's decisions, link by link, without DDS: each property against its
// closed form (binomial bounds for loss, the Gilbert–Elliott burst length and stationary loss,
// the jitter distributions' moments), reproducibility by seed, and the plan's validation.
#include "transport/fault_injector.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "transport/fault_plan.hpp"

namespace dofc::transport {
namespace {

using ::testing::HasSubstr;

FaultPlan Plan(std::vector<LinkRule> rules, uint64_t seed = 7,
               FaultPlan::Clock clock = FaultPlan::Clock::kLockstep) {
  FaultPlan p;
  p.seed = seed;
  p.rules = std::move(rules);
  p.clock = clock;
  p.period_s = 0.01;
  ValidateFaultPlan(p);
  return p;
}

LinkRule Rule(std::string from, std::string to) {
  LinkRule r;
  r.from = std::move(from);
  r.to = std::move(to);
  return r;
}

// 4.5 standard deviations of a binomial proportion: a bound a correct injector misses with
// probability ~7e-6 (and the streams are seeded, so the test is deterministic anyway).
double BinomialBound(double p, double n) { return 4.5 * std::sqrt(p * (1 - p) / n); }

TEST(FaultInjectorTest, BernoulliLossRateWithinTheBinomialBound) {
  LinkRule r = Rule("sa-2", "sa-9");
  r.loss = 0.2;
  const FaultPlan plan = Plan({r});
  LinkInjector link(plan, "sa-2", "sa-9", "dofc/measurement", 2);
  const int n = 20000;
  int dropped = 0;
  for (int k = 0; k < n; ++k) dropped += link.Decide(k, 0).drop ? 1 : 0;
  EXPECT_NEAR(dropped / double(n), 0.2, BinomialBound(0.2, n));
  EXPECT_EQ(link.counters().dropped_loss, static_cast<uint64_t>(dropped));
  EXPECT_EQ(link.counters().received, static_cast<uint64_t>(n));
  EXPECT_EQ(link.counters().gaps, 0u);
}

TEST(FaultInjectorTest, RuleSelectsOnlyItsLink) {
  LinkRule r = Rule("sa-2", "sa-9");
  r.loss = 1.0;
  const FaultPlan plan = Plan({r});
  LinkInjector other(plan, "sa-9", "sa-2", "dofc/measurement", 9);
  LinkInjector to_plant(plan, "sa-2", "plant", "dofc/command", 2);
  EXPECT_FALSE(other.active());
  EXPECT_FALSE(to_plant.active());
  for (int k = 0; k < 100; ++k) {
    EXPECT_FALSE(other.Decide(k, 0).drop);
    EXPECT_FALSE(to_plant.Decide(k, 0).drop);
  }
}

TEST(FaultInjectorTest, HeavyTailedDelaysAreClampedWithinInt64) {
  // A Pareto draw can exceed any clock (scale 1e300 ms here): clamped to kMaxInjectedDelayMs.
  LinkRule r = Rule("sa-2", "plant");
  r.jitter.kind = JitterSpec::Kind::kPareto;
  r.jitter.scale_ms = 1e300;
  r.jitter.shape = 1.0;
  const FaultPlan plan = Plan({r});
  LinkInjector link(plan, "sa-2", "plant", "dofc/command", 2);
  for (int k = 0; k < 50; ++k) {
    const auto v = link.Decide(k, 1000);
    ASSERT_FALSE(v.drop);
    EXPECT_GT(v.release_ns, 1000);
    EXPECT_LE(v.release_ns, 1000 + static_cast<int64_t>(kMaxInjectedDelayMs * 1e6));
    EXPECT_GE(v.release_cycle, k);
  }
}

TEST(FaultInjectorTest, GilbertElliottBurstsHaveTheConfiguredMeanLength) {
  LinkRule r = Rule("", "plant");
  r.burst.enabled = true;
  r.burst.p_good_to_bad = 0.05;
  r.burst.p_bad_to_good = 0.25;  // mean burst 4 samples
  const FaultPlan plan = Plan({r});
  LinkInjector link(plan, "sa-3", "plant", "dofc/command", 3);
  const int n = 200000;
  for (int k = 0; k < n; ++k) link.Decide(k, 0);
  const LinkCounters& c = link.counters();
  const double mean_burst = double(c.drop_run_samples) / double(c.drop_runs);
  // Burst lengths are geometric with mean 4 (std sqrt(1 - p) / p = 3.46); ~8300 bursts: the
  // mean's std is 0.038, and the bound 4.5 of them (seeded: the same draws every run).
  EXPECT_NEAR(mean_burst, 4.0, 4.5 * 3.46 / std::sqrt(double(c.drop_runs)))
      << c.drop_runs << " bursts";
  // Stationary loss = p_gb / (p_gb + p_bg).
  EXPECT_NEAR(double(c.dropped_burst) / n, 0.05 / 0.30, 0.01);
  EXPECT_GT(c.max_drop_run, 15u);  // geometric tail: some long bursts
}

TEST(FaultInjectorTest, LockstepDelayIsWholePeriodsRealtimeIsNanoseconds) {
  LinkRule r = Rule("", "plant");
  r.delay_ms = 30;
  LinkInjector lockstep(Plan({r}), "sa-2", "plant", "dofc/command", 2);
  const Verdict v = lockstep.Decide(10, 5'000);
  EXPECT_FALSE(v.drop);
  EXPECT_EQ(v.release_cycle, 13);
  EXPECT_EQ(v.release_ns, 5'000 + 30'000'000);
  // 25 ms at 10 ms periods: the sample is there at the third step after its own.
  r.delay_ms = 25;
  LinkInjector rounded(Plan({r}), "sa-2", "plant", "dofc/command", 2);
  EXPECT_EQ(rounded.Decide(0, 0).release_cycle, 3);
  EXPECT_EQ(lockstep.counters().delayed, 1u);
}

TEST(FaultInjectorTest, JitterDistributionsHaveTheirMoments) {
  struct Case {
    JitterSpec::Kind kind;
    double shape;
    double mean, mean_tol;
  };
  const double scale = 4.0;  // ms
  // Lomax mean = scale / (alpha - 1) for alpha > 1.
  for (const Case& c : {Case{JitterSpec::Kind::kUniform, 0, scale / 2, 0.05},
                        Case{JitterSpec::Kind::kShiftedExponential, 0, scale, 0.08},
                        Case{JitterSpec::Kind::kPareto, 3.0, scale / 2.0, 0.1}}) {
    LinkRule r = Rule("plant", "");
    r.delay_ms = 10;
    r.jitter.kind = c.kind;
    r.jitter.scale_ms = scale;
    r.jitter.shape = c.shape;
    const FaultPlan plan = Plan({r}, 11, FaultPlan::Clock::kRealtime);
    LinkInjector link(plan, "plant", "sa-2", "dofc/sensor", 2);
    const int n = 50000;
    double sum = 0.0, minimum = 1e9;
    for (int k = 0; k < n; ++k) {
      const double ms = static_cast<double>(link.Decide(k, 0).release_ns) / 1e6;
      sum += ms;
      minimum = std::min(minimum, ms);
    }
    EXPECT_NEAR(sum / n - 10.0, c.mean, c.mean_tol) << static_cast<int>(c.kind);
    EXPECT_GE(minimum, 10.0 - 1e-6) << "the fixed delay is the shift";
  }
  // Normal: symmetric around the fixed delay with the given standard deviation.
  LinkRule r = Rule("plant", "");
  r.delay_ms = 20;
  r.jitter.kind = JitterSpec::Kind::kNormal;
  r.jitter.scale_ms = 2.0;
  LinkInjector link(Plan({r}, 3, FaultPlan::Clock::kRealtime), "plant", "sa-2", "dofc/sensor", 2);
  double sum = 0, sum2 = 0;
  const int n = 50000;
  for (int k = 0; k < n; ++k) {
    const double ms = static_cast<double>(link.Decide(k, 0).release_ns) / 1e6;
    sum += ms;
    sum2 += ms * ms;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 20.0, 0.05);
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean), 2.0, 0.05);
}

TEST(FaultInjectorTest, SameSeedSameFateDifferentSeedOrLinkDifferent) {
  LinkRule r = Rule("", "");
  r.loss = 0.3;
  r.duplicate = 0.1;
  auto fates = [&](uint64_t seed, const std::string& from, uint32_t key) {
    const FaultPlan plan = Plan({r}, seed);
    LinkInjector link(plan, from, "plant", "dofc/command", key);
    std::vector<int> v;
    for (int k = 0; k < 500; ++k) {
      const Verdict x = link.Decide(k, 0);
      v.push_back(x.drop ? 0 : x.copies);
    }
    return v;
  };
  EXPECT_EQ(fates(7, "sa-2", 2), fates(7, "sa-2", 2));
  EXPECT_NE(fates(7, "sa-2", 2), fates(8, "sa-2", 2));
  EXPECT_NE(fates(7, "sa-2", 2), fates(7, "sa-9", 9));
}

TEST(FaultInjectorTest, DuplicationAndReorderingAreCounted) {
  LinkRule r = Rule("sa-2", "");
  r.duplicate = 0.1;
  r.reorder = 0.05;
  const FaultPlan plan = Plan({r});
  LinkInjector link(plan, "sa-2", "sa-9", "dofc/measurement", 2);
  const int n = 20000;
  int dup = 0, late = 0;
  for (int k = 0; k < n; ++k) {
    const Verdict v = link.Decide(k, 0);
    dup += v.copies == 2;
    late += v.release_cycle == k + 1;  // one period later: overtaken by the next sample
  }
  EXPECT_NEAR(dup / double(n), 0.1, BinomialBound(0.1, n));
  EXPECT_NEAR(late / double(n), 0.05, BinomialBound(0.05, n));
  EXPECT_EQ(link.counters().duplicated, static_cast<uint64_t>(dup));
  EXPECT_EQ(link.counters().reordered, static_cast<uint64_t>(late));
}

TEST(FaultInjectorTest, PartitionCutsOnlyCrossingLinksInItsWindow) {
  FaultPlan p;
  p.period_s = 0.01;
  p.partitions.push_back({{"sa-2"}, 1.0, 2.0, "test"});
  ValidateFaultPlan(p);
  LinkInjector crossing(p, "sa-9", "sa-2", "dofc/measurement", 9);
  LinkInjector inside(p, "sa-9", "plant", "dofc/command", 9);
  int dropped = 0;
  for (int k = 0; k < 300; ++k) {
    const bool d = crossing.Decide(k, 0).drop;
    dropped += d;
    EXPECT_EQ(d, k >= 100 && k < 200) << k;
    EXPECT_FALSE(inside.Decide(k, 0).drop);
  }
  EXPECT_EQ(crossing.counters().dropped_partition, 100u);
}

TEST(FaultInjectorTest, GapsAreStepsThatNeverArrivedNotInjectedDrops) {
  const FaultPlan plan = Plan({});
  LinkInjector link(plan, "sa-2", "plant", "dofc/command", 2);
  for (int k : {0, 1, 2, 5, 6, 9}) link.Decide(k, 0);
  EXPECT_EQ(link.counters().gaps, 4u);
  EXPECT_EQ(link.counters().dropped(), 0u);
}

TEST(FaultPlanTest, RefusesBadRulesNamingTheRule) {
  auto refuse = [](LinkRule r, const std::string& what) {
    r.origin = "net.pbtxt:4";
    FaultPlan p;
    p.rules.push_back(r);
    try {
      ValidateFaultPlan(p);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("net.pbtxt:4")) << e.what();
      EXPECT_THAT(e.what(), HasSubstr(what)) << e.what();
    }
  };
  LinkRule r;
  r.delay_ms = -1;
  refuse(r, "delay_ms = -1, expected a finite delay >= 0");
  r = {};
  r.loss = 1.5;
  refuse(r, "loss = 1.5, expected a probability in [0, 1]");
  r = {};
  r.to = "sattelite";
  refuse(r, "to = \"sattelite\" is not a node name");
  r = {};
  r.topic = "dofc/gain";
  refuse(r, "topic = \"dofc/gain\" cannot be injected");
  r = {};
  r.burst.enabled = true;
  r.burst.p_good_to_bad = 0.1;
  refuse(r, "burst_loss.p_bad_to_good = 0");
  r = {};
  r.start_s = 3;
  r.end_s = 2;
  refuse(r, "expected 0 <= start_s < end_s");
}

TEST(FaultPlanTest, RefusesContradictoryOverlappingRules) {
  LinkRule a = Rule("sa-2", "plant");
  a.delay_ms = 10;
  a.end_s = 5;
  a.origin = "net.pbtxt:3";
  LinkRule b = a;
  b.delay_ms = 20;
  b.start_s = 4;
  b.end_s = 8;
  b.origin = "net.pbtxt:7";
  FaultPlan p;
  p.rules = {a, b};
  try {
    ValidateFaultPlan(p);
    ADD_FAILURE() << "accepted overlapping delays";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("net.pbtxt:7: network.rule: contradicts the rule at "
                                    "net.pbtxt:3"));
    EXPECT_THAT(e.what(), HasSubstr("both set the delay"));
  }
  // Disjoint windows, or one delaying and one losing, are fine.
  p.rules[1].start_s = 5;
  EXPECT_NO_THROW(ValidateFaultPlan(p));
  p.rules[1].start_s = 0;
  p.rules[1].delay_ms = 0;
  p.rules[1].loss = 0.1;
  EXPECT_NO_THROW(ValidateFaultPlan(p));
}

TEST(FaultPlanTest, JsonRoundTrip) {
  LinkRule r = Rule("sa-2", "plant");
  r.delay_ms = 12.5;
  r.jitter = {JitterSpec::Kind::kPareto, 1.5, 2.5};
  r.burst = {true, 0.1, 0.3, 0.01, 0.9};
  r.duplicate = 0.01;
  r.reorder = 0.02;
  r.start_s = 1;
  r.end_s = 4;
  r.origin = "x:1";
  FaultPlan p = Plan({r}, 99, FaultPlan::Clock::kRealtime);
  p.partitions.push_back({{"sa-2", "coordinator"}, 2, 3, "x:9"});
  const FaultPlan q = FaultPlanFromJson(FaultPlanToJson(p), "faults.json");
  EXPECT_EQ(FaultPlanToJson(q), FaultPlanToJson(p));
  EXPECT_EQ(q.seed, 99u);
  EXPECT_EQ(q.clock, FaultPlan::Clock::kRealtime);
  ASSERT_EQ(q.rules.size(), 1u);
  EXPECT_EQ(q.rules[0].jitter.kind, JitterSpec::Kind::kPareto);
  EXPECT_DOUBLE_EQ(q.rules[0].burst.loss_bad, 0.9);
  try {
    FaultPlanFromJson(nlohmann::json{{"rules", {{{"loss", "lots"}}}}}, "faults.json");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("faults.json: rules[0]: field 'loss'"));
  }
}

TEST(FaultPlanTest, NodeNames) {
  EXPECT_TRUE(IsNodeName("plant"));
  EXPECT_TRUE(IsNodeName("recorder"));
  EXPECT_TRUE(IsNodeName("sa-12"));
  EXPECT_FALSE(IsNodeName("sa-"));
  EXPECT_FALSE(IsNodeName("sa-0"));
  EXPECT_FALSE(IsNodeName("sa-x"));
  EXPECT_FALSE(IsNodeName("Plant"));
  EXPECT_EQ(StationOfNode("sa-12"), 12u);
  EXPECT_EQ(StationOfNode("coordinator"), 0u);
}

}  // namespace
}  // namespace dofc::transport

// The injector between a real Cyclone reader and the node logic.
#include "test_support.hpp"
#include "transport/injecting_reader.hpp"

namespace dofc::transport {
namespace {

TEST(InjectingReaderTest, LockstepDelayDeliversAtTheReceiversStepAndCountsArrivals) {
  Participant participant(test_support::UniqueOptions("InjectingReaderLockstep"));
  LinkRule r;
  r.to = "plant";
  r.delay_ms = 20;  // two periods
  r.origin = "test";
  FaultPlan plan;
  plan.period_s = 0.01;
  plan.rules = {r};
  FaultInjector injector(plan, "plant");
  InjectingReader<dofc_wire_Command> reader(participant, &injector);
  Writer<dofc_wire_Command> writer(participant);
  ASSERT_TRUE(WaitForMatched(writer, 1, test_support::After(std::chrono::seconds(10))));
  std::vector<dofc_wire_Command> out;
  for (int64_t k = 0; k < 6; ++k) {
    dofc_wire_Command c{};
    c.station = 4;
    c.step = k;
    c.force = static_cast<double>(k);
    ASSERT_EQ(writer.Write(c), DDS_RETCODE_OK);
    // Wait until the sample of step k arrived (keep-last 1: one step at a time, as lockstep).
    const auto end = test_support::After(std::chrono::seconds(10));
    while (reader.ArrivedStep(4) < k && std::chrono::steady_clock::now() < end) {
      reader.Pull(8);
    }
    ASSERT_EQ(reader.ArrivedStep(4), k);
    reader.Release(out, {k, NowMonotonicNs()});
    if (k < 2) {
      EXPECT_TRUE(out.empty()) << "step " << k;
    } else {
      ASSERT_EQ(out.size(), 1u) << "step " << k;
      EXPECT_EQ(out[0].step, k - 2);
    }
  }
  const auto counters = injector.CountersJson();
  EXPECT_EQ(counters["totals"]["received"], 6);
  EXPECT_EQ(counters["totals"]["delayed"], 6);
  EXPECT_EQ(counters["links"][0]["from"], "sa-4");
  EXPECT_EQ(counters["links"][0]["to"], "plant");
}

TEST(InjectingReaderTest, WithoutInjectorSamplesPassStraightThrough) {
  Participant participant(test_support::UniqueOptions("InjectingReaderPass"));
  InjectingReader<dofc_wire_SensorSample> reader(participant, nullptr);
  reader.OnlyStation(3);
  Writer<dofc_wire_SensorSample> writer(participant);
  ASSERT_TRUE(WaitForMatched(writer, 1, test_support::After(std::chrono::seconds(10))));
  for (uint32_t st : {2u, 3u}) {
    dofc_wire_SensorSample s{};
    s.station = st;
    s.step = 5;
    ASSERT_EQ(writer.Write(s), DDS_RETCODE_OK);
  }
  std::vector<dofc_wire_SensorSample> out, all;
  const auto end = test_support::After(std::chrono::seconds(10));
  while (all.empty() && std::chrono::steady_clock::now() < end) {
    reader.Take(out, 8, {0, 0});
    all.insert(all.end(), out.begin(), out.end());
  }
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].station, 3u);
  EXPECT_EQ(reader.ArrivedStep(3), 5);
  EXPECT_EQ(reader.ArrivedStep(2), -1);
  EXPECT_EQ(reader.NextReleaseNs(), std::numeric_limits<int64_t>::max());
}

// Realtime's critical-path readers ask for best effort from the (always reliable) writers:
// they match them, get their samples, and the QoS Cyclone holds says best effort.
TEST(InjectingReaderTest, BestEffortReaderMatchesTheReliableWriterAndGetsItsSamples) {
  Participant participant(test_support::UniqueOptions("InjectingReaderBestEffort"));
  InjectingReader<dofc_wire_Command> reader(participant, nullptr, CycleReliability::kBestEffort);
  Writer<dofc_wire_Command> writer(participant, StationPartition(participant.partition(), 4));
  ASSERT_TRUE(WaitForMatched(writer, 1, test_support::After(std::chrono::seconds(10))));
  Qos got;
  ASSERT_EQ(dds_get_qos(reader.handle(), got.get()), DDS_RETCODE_OK);
  dds_reliability_kind_t kind{};
  dds_duration_t blocking = 0;
  ASSERT_TRUE(dds_qget_reliability(got.get(), &kind, &blocking));
  EXPECT_EQ(kind, DDS_RELIABILITY_BEST_EFFORT);
  ASSERT_EQ(dds_get_qos(writer.handle(), got.get()), DDS_RETCODE_OK);
  ASSERT_TRUE(dds_qget_reliability(got.get(), &kind, &blocking));
  EXPECT_EQ(kind, DDS_RELIABILITY_RELIABLE);
  dofc_wire_Command c{};
  c.station = 4;
  c.step = 9;
  ASSERT_EQ(writer.Write(c), DDS_RETCODE_OK);
  std::vector<dofc_wire_Command> out, all;
  const auto end = test_support::After(std::chrono::seconds(10));
  while (all.empty() && std::chrono::steady_clock::now() < end) {
    reader.Take(out, 8, {0, 0});
    all.insert(all.end(), out.begin(), out.end());
  }
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].step, 9);
  EXPECT_EQ(reader.ArrivedStep(4), 9);
}

}  // namespace
}  // namespace dofc::transport
