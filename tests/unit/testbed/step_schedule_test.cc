#include "testbed/step_schedule.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace dofc::nodes {
namespace {

constexpr int64_t kMs = 1'000'000;
using Policy = StepSchedule::Policy;

// A 1 kHz schedule anchored at 10 ms, commands until half a period.
StepSchedule At1kHz(Policy p) { return StepSchedule(10 * kMs, kMs, 0.5, p); }

TEST(StepSchedule, OnTimeStepsCountNothing) {
  for (Policy p : {Policy::kCatchUp, Policy::kReAnchor}) {
    StepSchedule s = At1kHz(p);
    for (int64_t k = 0; k < 100; ++k) {
      // Woken a little after the due time, as a sleep does.
      EXPECT_EQ(s.Begin(k, 10 * kMs + k * kMs + 20'000), 10 * kMs + k * kMs);
      EXPECT_EQ(s.Deadline(k), 10 * kMs + k * kMs + kMs / 2);
    }
    EXPECT_EQ(s.overruns(), 0);
    EXPECT_EQ(s.after_deadline(), 0);
    EXPECT_EQ(s.slips(), 0);
    EXPECT_EQ(s.slipped_ns(), 0);
    EXPECT_EQ(s.max_behind_ns(), 20'000);
  }
}

TEST(StepSchedule, AStepPastItsDeadlineButWithinThePeriodIsLateNotAnOverrun) {
  for (Policy p : {Policy::kCatchUp, Policy::kReAnchor}) {
    StepSchedule s = At1kHz(p);
    EXPECT_EQ(s.Begin(3, 13 * kMs + 700'000), 13 * kMs);  // 0.7 periods late
    EXPECT_EQ(s.after_deadline(), 1);
    EXPECT_EQ(s.overruns(), 0);
    EXPECT_EQ(s.slips(), 0);
    EXPECT_EQ(s.Due(4), 14 * kMs) << "no re-anchoring within a period";
  }
}

// A 5 ms stall before step 3: catch-up keeps the anchor, so the steps after it are behind
// (and past their deadlines) until the plant has run them back to back; every one that began
// a whole period late is an overrun.
TEST(StepSchedule, CatchUpKeepsTheAnchorAndCountsEveryStepBehind) {
  StepSchedule s = At1kHz(Policy::kCatchUp);
  int64_t now = 18 * kMs;  // step 3 due at 13 ms: 5 periods late
  for (int64_t k = 3; k < 20; ++k) {
    const int64_t due = s.Begin(k, now);
    EXPECT_EQ(due, 10 * kMs + k * kMs);
    now = std::max(now, due) + 600'000;  // each step's work: 0.6 ms, no sleep while behind
  }
  // Behind by 5, 4.6, 4.2, ... ms (0.4 ms made up per step): steps 3..12 more than a period
  // late, steps 3..14 past their deadline (1.0 and 0.6 ms behind); step 15 is 0.2 ms behind,
  // and the plant sleeps again from step 16.
  EXPECT_EQ(s.overruns(), 10);
  EXPECT_EQ(s.after_deadline(), 12);
  EXPECT_EQ(s.slips(), 0);
  EXPECT_EQ(s.slipped_ns(), 0);
  EXPECT_EQ(s.max_behind_ns(), 5 * kMs);
  EXPECT_EQ(s.Due(20), 30 * kMs);
}

// The same stall with re-anchoring: the overrun step is due when it begins, the 5 ms are
// counted as skipped, and the steps after it are on the new schedule.
TEST(StepSchedule, ReAnchorMovesTheScheduleAndCountsTheSkippedTime) {
  StepSchedule s = At1kHz(Policy::kReAnchor);
  int64_t now = 18 * kMs;
  for (int64_t k = 3; k < 20; ++k) {
    const int64_t due = s.Begin(k, now);
    now = std::max(now, due) + 600'000;
  }
  EXPECT_EQ(s.overruns(), 1) << "the stalled step is counted";
  EXPECT_EQ(s.after_deadline(), 1) << "so is its missed deadline";
  EXPECT_EQ(s.slips(), 1);
  EXPECT_EQ(s.slipped_ns(), 5 * kMs);
  EXPECT_EQ(s.max_behind_ns(), 5 * kMs);
  EXPECT_EQ(s.Due(3), 18 * kMs);
  EXPECT_EQ(s.Due(20), 35 * kMs);
  EXPECT_EQ(s.Deadline(4), 19 * kMs + kMs / 2);
}

// A plant whose every step takes longer than the period: re-anchoring does not make it
// look on time; each slip is an overrun, and the skipped time adds up.
TEST(StepSchedule, ReAnchorStillCountsAPlantThatNeverKeepsUp) {
  StepSchedule s = At1kHz(Policy::kReAnchor);
  int64_t now = 10 * kMs;
  for (int64_t k = 0; k < 1000; ++k) {
    const int64_t due = s.Begin(k, now);
    now = std::max(now, due) + 1'300'000;  // 1.3 ms of work per 1 ms step
  }
  // Behind by 0.3, 0.6, 0.9, 1.2 ms (re-anchored there), 0.3, ...: every 4th step (k = 4, 8,
  // ..., 996) an overrun, and those 0.6, 0.9 and 1.2 ms behind past their deadline.
  EXPECT_EQ(s.overruns(), 249);
  EXPECT_EQ(s.slips(), 249);
  EXPECT_EQ(s.after_deadline(), 250 + 250 + 249);
  EXPECT_NEAR(static_cast<double>(s.slipped_ns()), 249 * 1.2e6, 1.0);
}

TEST(StepSchedule, PolicyNamesRoundTrip) {
  for (Policy p : {Policy::kCatchUp, Policy::kReAnchor}) {
    EXPECT_EQ(ParseSchedulePolicy(SchedulePolicyName(p)), p);
  }
  EXPECT_EQ(ParseSchedulePolicy("slip"), std::nullopt);
  EXPECT_STREQ(SchedulePolicyName(Policy::kCatchUp), "catch-up");
}

}  // namespace
}  // namespace dofc::nodes
