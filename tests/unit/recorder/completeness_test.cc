// The recorder's completeness accounting: step gaps per writer and key, out-of-order steps,
// distinct writers, and the injected counts read from the nodes' summary files.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "recorder/completeness.hpp"
#include "recorder/topic_codec.hpp"

namespace dofc::recorder {
namespace {

SampleFacts Step(int64_t step, uint64_t key) {
  SampleFacts f;
  f.has_step = true;
  f.step = step;
  f.key = key;
  return f;
}

TEST(Completeness, CountsGapsPerWriterAndKeyAndOutOfOrderSteps) {
  Completeness c(2);
  // Topic 0, writer 11: station 2 steps 0,1,2,5 (gap of 2) and station 9 steps 0,1,2 (none).
  for (int64_t k : {0, 1, 2, 5}) c.Observe(0, 11, Step(k, 2));
  for (int64_t k : {0, 1, 2}) c.Observe(0, 11, Step(k, 9));
  // Writer 12 on the same key starts its own sequence (a restarted node): no gap from 5 to 0.
  for (int64_t k : {0, 1}) c.Observe(0, 12, Step(k, 2));
  // Topic 1: 0, 2, 1 -> one gap (0 -> 2) and one out of order (1 after 2).
  for (int64_t k : {0, 2, 1}) c.Observe(1, 11, Step(k, 0));
  EXPECT_EQ(c.at(0).received, 9u);
  EXPECT_EQ(c.at(0).step_gaps, 2u);
  EXPECT_EQ(c.at(0).out_of_order, 0u);
  EXPECT_EQ(c.at(0).writers, 2u);
  EXPECT_EQ(c.at(1).step_gaps, 1u);
  EXPECT_EQ(c.at(1).out_of_order, 1u);
  c.at(1).dds_sample_lost = 3;
  c.at(1).dds_sample_rejected = 1;
  EXPECT_EQ(c.at(1).LostInDds(), 4u);  // Cyclone's own counts; gaps stay apart
  EXPECT_EQ(c.at(0).LostInDds(), 0u);
}

// The plant's sensor writer carries every station at every step: a station whose first or last
// steps never arrived while the others' did is short at an end, which no pair of consecutive
// samples shows (a recording once lacked station 2's step 0 and said 0 gaps).
TEST(Completeness, CountsStepsAKeyLacksAtEitherEndAgainstItsWritersOtherKeys) {
  Completeness c(1);
  for (int64_t k : {1, 2, 3, 4}) c.Observe(0, 11, Step(k, 2));  // lacks 0 and 5
  for (int64_t k : {0, 1, 2, 3, 4, 5}) c.Observe(0, 11, Step(k, 9));
  for (int64_t k : {0, 1, 2, 3, 5}) c.Observe(0, 11, Step(k, 4));  // a gap inside: 4
  // Another writer's range does not count: writer 12 (a restarted node) from step 3 on.
  for (int64_t k : {3, 4}) c.Observe(0, 12, Step(k, 2));
  EXPECT_EQ(c.at(0).step_gaps, 1u);  // between consecutive samples only
  EXPECT_EQ(c.EndGaps(0), 2u);
  std::vector<const TopicCodec*> topics{AllTopics().front().get()};
  EXPECT_EQ(c.ToJson(topics, {})[topics[0]->topic()]["step_gaps"], 3u);
  // One key per writer (a pair's command writer): nothing to compare with.
  Completeness single(1);
  for (int64_t k : {5, 6, 7}) single.Observe(0, 21, Step(k, 2));
  EXPECT_EQ(single.EndGaps(0), 0u);
}

TEST(Completeness, ReadsInjectedDropsByTopicFromTheNodesSummaries) {
  char tmpl[] = "/tmp/dofc-completeness-XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::filesystem::path dir(tmpl);
  std::ofstream(dir / "plant.json")
      << R"({"injection": {"links": [{"topic": "dofc/command", "dropped": {"loss": 4, "burst": 1, "partition": 0}}]}})";
  std::ofstream(dir / "sa-2.json")
      << R"({"injection": {"links": [{"topic": "dofc/sensor", "dropped": 2}, {"topic": "dofc/measurement", "dropped": {"loss": 3}}]}})";
  std::ofstream(dir / "sa-9.json") << R"({"injection": null, "commands": 10})";
  std::ofstream(dir / "trajectory.json") << R"({"injected": {"dofc/sensor": 100}})";  // not a node file
  std::vector<const TopicCodec*> topics;
  for (const auto& t : AllTopics()) topics.push_back(t.get());
  Completeness c(topics.size());
  const std::string source = c.ReadInjected(dir, topics);
  EXPECT_EQ(source, "from plant.json sa-2.json");
  for (size_t i = 0; i < topics.size(); ++i) {
    const std::string t = topics[i]->topic();
    const uint64_t want = t == "dofc/command" ? 5 : t == "dofc/sensor" ? 2 : t == "dofc/measurement" ? 3 : 0;
    EXPECT_EQ(c.at(i).injected, want) << t;
  }
  Completeness none(topics.size());
  EXPECT_EQ(none.ReadInjected(dir / "missing", topics),
            "none found in the nodes' summaries: 0 assumed");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dofc::recorder
