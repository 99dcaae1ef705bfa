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

class ProgressLine : public ::testing::Test {
 protected:
  void SetUp() override { out_ = std::tmpfile(); }
  void TearDown() override { std::fclose(out_); }
  std::FILE* out_ = nullptr;
};

TEST_F(ProgressLine, FitsEightyColumnsAndShowsTheLateCount) {
  Progress p(out_, Progress::Verbosity::kNormal, "ex21-test", 3'000'000, 100.0);
  p.Update(
      1'234'567, 12,
      {{"lat50", 868.0}, {"lat99", 123456.0}, {"late", 98765}, {"missing", 43210}, {"e", 0.5}});
  const std::string line = p.Line();
  EXPECT_LE(line.size(), 80u) << line;
  EXPECT_THAT(line, HasSubstr("late 98765"));
  EXPECT_THAT(line, HasSubstr("miss 43210"));
  EXPECT_THAT(line, HasSubstr("lat 868/123456us"));
  EXPECT_THAT(line, HasSubstr("ep 12"));
  EXPECT_THAT(line, HasSubstr("t 12345.67/30000.00s"));
  // A long label is cut, never the numbers.
  Progress q(out_, Progress::Verbosity::kNormal, std::string(100, 'x'), 3'000'000, 100.0);
  q.Update(1'234'567, 12, {{"lat50", 868.0}, {"lat99", 2000.0}, {"late", 3}, {"missing", 1}});
  EXPECT_LE(q.Line().size(), 80u) << q.Line();
  EXPECT_THAT(q.Line(), HasSubstr("~] t 12345.67"));
  EXPECT_THAT(q.Line(), HasSubstr("late 3"));
}

TEST_F(ProgressLine, NoSampleIsNotAZero) {
  Progress p(out_, Progress::Verbosity::kNormal, "ex21", 800, 100.0);
  p.Update(10, 1, {{"lat50", 0.0}, {"lat99", 0.0}, {"late", 0}, {"missing", 0}, {"e", 1.0}});
  const std::string line = p.Line();
  EXPECT_THAT(line, HasSubstr("lat n/a late"));
  EXPECT_THAT(line, Not(HasSubstr(" 0us")));
  EXPECT_THAT(line, HasSubstr("--Hz"));  // warming up: no rate measured yet
  EXPECT_THAT(line, Not(HasSubstr(" 0Hz")));
  EXPECT_THAT(line, HasSubstr("E/E0 1"));
  // The plant may say how many samples it has: none means n/a whatever the quantiles say.
  p.Update(11, 1, {{"lat50", 5.0}, {"lat99", 7.0}, {"lat_samples", 0}});
  EXPECT_THAT(p.Line(), HasSubstr("lat n/a late"));
}

}  // namespace
}  // namespace dofc::nodes
