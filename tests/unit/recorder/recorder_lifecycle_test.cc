// When the recorder says READY and when it stops (RecorderLifecycle), on given times; no DDS.
#include "recorder/recorder_lifecycle.hpp"

#include <gtest/gtest.h>

#include "dofc.h"

namespace dofc::recorder {
namespace {

using Clock = RecorderLifecycle::Clock;
using std::chrono::milliseconds;

const std::vector<std::string> kTopics{"dofc/sensor", "dofc/measurement", "dofc/command",
                                       "dofc/gain",   "dofc/status",      "dofc/plant_state"};

TEST(RecorderLifecycle, WaitsForEveryWriterOfTheRunsPairsThenAtMostUntilTheDeadline) {
  EXPECT_EQ(RecorderLifecycle::ExpectedWriters("dofc/measurement", 3), 3u);
  EXPECT_EQ(RecorderLifecycle::ExpectedWriters("dofc/command", 3), 3u);
  EXPECT_EQ(RecorderLifecycle::ExpectedWriters("dofc/status", 3), 5u);
  EXPECT_EQ(RecorderLifecycle::ExpectedWriters("dofc/sensor", 3), 1u);
  EXPECT_EQ(RecorderLifecycle::ExpectedWriters("dofc/plant_state", 3), 1u);
  const Clock::time_point t0{};
  RecorderLifecycle l(2, t0 + milliseconds(1000), 1.5);
  EXPECT_EQ(l.CheckReady(kTopics, {1, 2, 2, 1, 3, 1}, t0), nullptr);  // one status writer short
  EXPECT_FALSE(l.ready());
  EXPECT_STREQ(l.CheckReady(kTopics, {1, 2, 2, 1, 4, 1}, t0 + milliseconds(200)), "matched");
  EXPECT_TRUE(l.ready());
  EXPECT_EQ(l.CheckReady(kTopics, {1, 2, 2, 1, 4, 1}, t0 + milliseconds(400)), nullptr);  // once

  RecorderLifecycle late(2, t0 + milliseconds(1000), 1.5);
  EXPECT_EQ(late.CheckReady(kTopics, {0, 0, 0, 0, 0, 0}, t0 + milliseconds(1000)), nullptr);
  EXPECT_STREQ(late.CheckReady(kTopics, {0, 0, 0, 0, 0, 0}, t0 + milliseconds(1001)),
               "ready timeout: not every writer matched");
  // Pairs unknown: ready at once.
  RecorderLifecycle unknown(-1, t0 + milliseconds(1000), 1.5);
  EXPECT_STREQ(unknown.CheckReady(kTopics, {0, 0, 0, 0, 0, 0}, t0), "matched");
}

TEST(RecorderLifecycle, StopsOnceEveryNodeFinishedAndTheDataWasQuietOrTheDrainIsOver) {
  const Clock::time_point t0{};
  RecorderLifecycle l(1, t0, 1.5);  // the plant, the coordinator, sa-2
  EXPECT_EQ(l.stopped_by(), "signal");
  l.ObserveStatus("sa-2", dofc_wire_NODE_DONE, t0);
  l.ObserveStatus("plant", dofc_wire_NODE_RUNNING, t0);
  EXPECT_FALSE(l.plant_done());
  EXPECT_FALSE(l.Drained(t0 + milliseconds(5000), t0));  // not before the plant's end
  l.ObserveStatus("plant", dofc_wire_NODE_DONE, t0 + milliseconds(100));
  EXPECT_TRUE(l.plant_done());
  EXPECT_EQ(l.stopped_by(), "plant NODE_DONE");
  // The coordinator has not finished: only the drain time ends it.
  EXPECT_FALSE(l.Drained(t0 + milliseconds(1000), t0));
  EXPECT_TRUE(l.Drained(t0 + milliseconds(1600), t0 + milliseconds(1590)));
  l.ObserveStatus("coordinator", dofc_wire_NODE_FAILED, t0 + milliseconds(300));
  // Every node finished: 200 ms without data.
  EXPECT_FALSE(l.Drained(t0 + milliseconds(500), t0 + milliseconds(300)));
  EXPECT_TRUE(l.Drained(t0 + milliseconds(501), t0 + milliseconds(300)));
  // The plant's first end counts; a later FAILED changes nothing.
  l.ObserveStatus("plant", dofc_wire_NODE_FAILED, t0 + milliseconds(400));
  EXPECT_EQ(l.stopped_by(), "plant NODE_DONE");
  l.StopForMaxDuration();
  EXPECT_EQ(l.stopped_by(), "max duration");
}

TEST(RecorderLifecycle, APlantThatFailedStopsTheRecordingAfterTheDrainWithPairsUnknown) {
  const Clock::time_point t0{};
  RecorderLifecycle l(-1, t0, 0.5);
  l.ObserveStatus("plant", dofc_wire_NODE_FAILED, t0);
  EXPECT_EQ(l.stopped_by(), "plant NODE_FAILED");
  // With the pairs unknown nobody else is waited for: quiet data is enough.
  EXPECT_FALSE(l.Drained(t0 + milliseconds(150), t0));
  EXPECT_TRUE(l.Drained(t0 + milliseconds(250), t0));
}

}  // namespace
}  // namespace dofc::recorder
