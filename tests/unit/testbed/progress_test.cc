// The live status line (issue 18): at most 80 columns, the late count shown, "n/a" where the
// plant has no latency sample yet, no "0 Hz" before the rate is measured.
#include "testbed/progress.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace dofc::nodes {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// The plant's live figures as NodeStatus.progress carries them.
dofc_wire_NodeProgress Live(double p50, double p99, uint64_t late, uint64_t missing, double energy,
                            uint64_t samples = 1) {
  return {.latency_p50_us = p50,
          .latency_p99_us = p99,
          .latency_samples = samples,
          .late = late,
          .missing = missing,
          .energy = energy,
          .steps = 3'000'000};
}

class ProgressLine : public ::testing::Test {
 protected:
  void SetUp() override { out_ = std::tmpfile(); }
  void TearDown() override { std::fclose(out_); }
  std::FILE* out_ = nullptr;
};

TEST_F(ProgressLine, FitsEightyColumnsAndShowsTheLateCount) {
  Progress p(out_, Progress::Verbosity::kNormal, "ex21-test", 3'000'000, 100.0);
  p.Update(1'234'567, 12, Live(868.0, 123456.0, 98765, 43210, 0.5));
  const std::string line = p.Line();
  EXPECT_LE(line.size(), 80u) << line;
  EXPECT_THAT(line, HasSubstr("late 98765"));
  EXPECT_THAT(line, HasSubstr("miss 43210"));
  EXPECT_THAT(line, HasSubstr("lat 868/123456us"));
  EXPECT_THAT(line, HasSubstr("ep 12"));
  EXPECT_THAT(line, HasSubstr("t 12345.67/30000.00s"));
  // A long label is cut, never the numbers.
  Progress q(out_, Progress::Verbosity::kNormal, std::string(100, 'x'), 3'000'000, 100.0);
  q.Update(1'234'567, 12, Live(868.0, 2000.0, 3, 1, 0.0));
  EXPECT_LE(q.Line().size(), 80u) << q.Line();
  EXPECT_THAT(q.Line(), HasSubstr("~] t 12345.67"));
  EXPECT_THAT(q.Line(), HasSubstr("late 3"));
}

TEST_F(ProgressLine, NoSampleIsNotAZero) {
  Progress p(out_, Progress::Verbosity::kNormal, "ex21", 800, 100.0);
  p.Update(10, 1, Live(0.0, 0.0, 0, 0, 1.0));
  const std::string line = p.Line();
  EXPECT_THAT(line, HasSubstr("lat n/a late"));
  EXPECT_THAT(line, Not(HasSubstr(" 0us")));
  EXPECT_THAT(line, HasSubstr("--Hz"));  // warming up: no rate measured yet
  EXPECT_THAT(line, Not(HasSubstr(" 0Hz")));
  EXPECT_THAT(line, HasSubstr("E/E0 1"));
  // The plant may say how many samples it has: none means n/a whatever the quantiles say.
  p.Update(11, 1, Live(5.0, 7.0, 0, 0, 1.0, /*samples=*/0));
  EXPECT_THAT(p.Line(), HasSubstr("lat n/a late"));
  p.Update(12, 1, Live(5.0, 7.0, 0, 0, 0.5));
  EXPECT_THAT(p.Line(), HasSubstr("lat 5/7us late"));
  EXPECT_THAT(p.Line(), HasSubstr("E/E0 0.5"));  // relative to the first figure, 1
}

}  // namespace
}  // namespace dofc::nodes
