#include "testbed/command_collector.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace dofc::nodes {
namespace {

constexpr int64_t kMs = 1'000'000;

dofc_wire_Command Cmd(uint32_t station, int64_t step, double force, int64_t sample_step = -2,
                      uint32_t epoch = 1) {
  dofc_wire_Command c{};
  c.station = station;
  c.step = step;
  c.sample_step = sample_step == -2 ? step : sample_step;
  c.epoch = epoch;
  c.force = force;
  return c;
}

CommandCollector Realtime() {
  return CommandCollector({.stations = {2, 9}, .realtime = true, .watchdog_ns = 50 * kMs,
                           .max_age_steps = 3});
}

// Step k of a 1 kHz loop: sensors out at k ms.
void Begin(CommandCollector& c, int64_t k) { c.BeginStep(k, k * kMs); }

TEST(CommandCollector, OnTimeCommandsAreAppliedAndTimed) {
  CommandCollector c = Realtime();
  const std::vector<int64_t> arrived{0, 0};
  Eigen::VectorXd u(2);
  Begin(c, 0);
  c.Deliver(Cmd(2, 0, 1.5), 300'000);
  EXPECT_FALSE(c.Complete(arrived));
  c.Deliver(Cmd(9, 0, -2.0), 400'000);
  EXPECT_TRUE(c.Complete(arrived));
  EXPECT_EQ(c.Apply(450'000, arrived, u), 1u);
  EXPECT_DOUBLE_EQ(u(0), 1.5);
  EXPECT_DOUBLE_EQ(u(1), -2.0);
  EXPECT_EQ(c.late(), 0);
  EXPECT_EQ(c.latency().count(), 2u);
  EXPECT_EQ(c.latency().max_ns(), 400'000);
  EXPECT_EQ(c.late_latency().count(), 0u);
}

TEST(CommandCollector, LateCommandIsHeldOverAndStillTimedWithItsRealArrival) {
  CommandCollector c = Realtime();
  const std::vector<int64_t> arrived{1, 1};
  Eigen::VectorXd u(2);
  Begin(c, 0);
  c.Deliver(Cmd(2, 0, 1.0), 200'000);
  c.Deliver(Cmd(9, 0, 1.0), 200'000);
  c.Apply(500'000, arrived, u);
  Begin(c, 1);
  c.Deliver(Cmd(2, 1, 2.0), kMs + 200'000);
  EXPECT_FALSE(c.Complete(arrived));
  // Station 9's command of step 1 misses the deadline: step 1 applies its step-0 command.
  c.Apply(kMs + kMs / 2, arrived, u);
  EXPECT_DOUBLE_EQ(u(0), 2.0);
  EXPECT_DOUBLE_EQ(u(1), 1.0);
  EXPECT_EQ(c.late(), 1);
  EXPECT_EQ(c.held(), 1);
  // It arrives 1.7 ms after its sensors, during step 2: timed, late and stale.
  Begin(c, 2);
  c.Deliver(Cmd(9, 1, 3.0), kMs + 1'700'000);
  EXPECT_EQ(c.latency().count(), 4u);
  EXPECT_EQ(c.late_latency().count(), 1u);
  EXPECT_EQ(c.late_latency().max_ns(), 1'700'000);
  EXPECT_EQ(c.stale(), 1);
  EXPECT_EQ(c.latency().max_ns(), 1'700'000);
}

TEST(CommandCollector, CommandAfterItsStepClosedIsLateEvenBeforeTheNextStep) {
  CommandCollector c = Realtime();
  const std::vector<int64_t> arrived{0, 0};
  Eigen::VectorXd u(2);
  Begin(c, 0);
  c.Deliver(Cmd(2, 0, 1.0), 300'000);
  c.Apply(500'000, arrived, u);        // the plant closes step 0 without station 9
  c.Deliver(Cmd(9, 0, 1.0), 600'000);  // after that, before step 1
  EXPECT_EQ(c.late(), 1);
  EXPECT_EQ(c.late_latency().count(), 1u);
  EXPECT_EQ(c.late_latency().max_ns(), 600'000);
  EXPECT_EQ(c.latency().count(), 2u);
}

TEST(CommandCollector, DuplicatesAndOvertakenCommandsAreIgnored) {
  CommandCollector c = Realtime();
  Begin(c, 5);
  c.Deliver(Cmd(2, 5, 1.0), 5 * kMs + 100'000);
  c.Deliver(Cmd(2, 5, 9.0), 5 * kMs + 150'000);  // duplicate
  c.Deliver(Cmd(2, 4, 9.0), 5 * kMs + 160'000);  // overtaken
  c.Deliver(Cmd(77, 5, 9.0), 5 * kMs + 160'000);  // not a pair of this run
  EXPECT_EQ(c.latency().count(), 1u);
  EXPECT_EQ(c.untimed(), 1) << "the overtaken one is counted, the duplicate is not";
  Eigen::VectorXd u(2);
  c.Apply(5 * kMs + kMs / 2, std::vector<int64_t>{5, 5}, u);
  EXPECT_DOUBLE_EQ(u(0), 1.0);
}

TEST(CommandCollector, WatchdogZeroesASilentStationAndReportsItsReturn) {
  CommandCollector c = Realtime();
  const std::vector<int64_t> arrived{0, 0};
  Eigen::VectorXd u(2);
  Begin(c, 0);
  c.Deliver(Cmd(2, 0, 1.0), 100'000);
  c.Deliver(Cmd(9, 0, 1.0), 100'000);
  c.Apply(400'000, arrived, u);
  // Station 9 says nothing for 60 ms (watchdog 50 ms); station 2 keeps commanding.
  for (int64_t k = 1; k <= 60; ++k) {
    Begin(c, k);
    c.Deliver(Cmd(2, k, 1.0), k * kMs + 100'000);
    c.Apply(k * kMs + kMs / 2, arrived, u);
  }
  EXPECT_DOUBLE_EQ(u(1), 0.0);
  ASSERT_EQ(c.events().size(), 1u);
  EXPECT_EQ(c.events()[0].station, 9);
  EXPECT_STREQ(c.events()[0].what, "watchdog_zero");
  EXPECT_EQ(c.events()[0].step, 50);
  Begin(c, 61);
  c.Deliver(Cmd(9, 61, 4.0), 61 * kMs + 100'000);
  c.Apply(61 * kMs + kMs / 2, arrived, u);
  EXPECT_DOUBLE_EQ(u(1), 4.0);
  ASSERT_EQ(c.events().size(), 2u);
  EXPECT_STREQ(c.events()[1].what, "command_resumed");
}

TEST(CommandCollector, DataAgeRuleRefusesCommandsFromOldSamples) {
  CommandCollector c = Realtime();  // max_age_steps 3
  Eigen::VectorXd u(2);
  Begin(c, 10);
  c.Deliver(Cmd(2, 10, 1.0, /*sample_step=*/6), 10 * kMs + 100'000);  // age 4 > 3
  c.Deliver(Cmd(9, 10, 1.0, /*sample_step=*/7), 10 * kMs + 100'000);  // age 3
  c.Apply(10 * kMs + kMs / 2, std::vector<int64_t>{10, 10}, u);
  EXPECT_DOUBLE_EQ(u(0), 0.0);
  EXPECT_DOUBLE_EQ(u(1), 1.0);
  EXPECT_EQ(c.too_old(), 1);
  EXPECT_EQ(c.missing(), 1);
  ASSERT_EQ(c.age_histogram().size(), 4u);
  EXPECT_EQ(c.age_histogram()[3], 1);
}

TEST(CommandCollector, LockstepWaitsForWhatWasSentNotForWhatWasDelivered) {
  CommandCollector c({.stations = {2, 9}, .realtime = false, .watchdog_ns = 50 * kMs,
                      .max_age_steps = 100});
  Begin(c, 3);
  // Station 9's command of step 3 arrived (the injector holds it): complete, and the applied
  // force is its older one.
  c.Deliver(Cmd(2, 3, 1.0), 3 * kMs + 10);
  c.Deliver(Cmd(9, 2, 7.0), 3 * kMs + 10);
  EXPECT_FALSE(c.Complete(std::vector<int64_t>{3, 2}));
  EXPECT_TRUE(c.Complete(std::vector<int64_t>{3, 3}));
  Eigen::VectorXd u(2);
  c.Apply(3 * kMs + 20, std::vector<int64_t>{3, 3}, u);
  EXPECT_DOUBLE_EQ(u(1), 7.0);
  EXPECT_EQ(c.late(), 0);  // lockstep has no deadline
  EXPECT_EQ(c.late_latency().count(), 0u);
}

TEST(CommandCollector, CommandsOlderThanTheKeptHistoryAreCountedUntimed) {
  CommandCollector c = Realtime();
  Begin(c, 3);
  Begin(c, CommandCollector::kSampleHistory + 3);  // the ring slot of step 3 is reused
  c.Deliver(Cmd(2, 3, 1.0), 0);
  EXPECT_EQ(c.untimed(), 1);
  EXPECT_EQ(c.latency().count(), 0u);
}

TEST(CommandCollector, RefusesABadStationList) {
  EXPECT_THROW(CommandCollector({.stations = {}}), std::invalid_argument);
  try {
    CommandCollector({.stations = {2, 2}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "CommandCollector: a station is listed twice");
  }
}

TEST(CommandCollector, JsonHasUncensoredLatencyAndNullsWhenNothingWasTimed) {
  CommandCollector c = Realtime();
  const nlohmann::json j = c.Summary();
  EXPECT_TRUE(j["latency_us"]["p50"].is_null());
  EXPECT_TRUE(j["late_latency_us"]["p999"].is_null());
  EXPECT_EQ(j["late"], 0);
  EXPECT_TRUE(j.contains("latency_histogram_us"));
}

}  // namespace
}  // namespace dofc::nodes
