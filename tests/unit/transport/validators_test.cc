// The per-topic validators (no DDS: plain checks of a sample against the receiver's context),
// the writer pins they share, the step window, and the refusal log's JSON.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>
#include <string>

#include "transport/command_validator.hpp"
#include "transport/measurement_validator.hpp"
#include "transport/refusal_log.hpp"
#include "transport/sensor_validator.hpp"
#include "transport/status_validator.hpp"

namespace dofc::transport {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
using R = RefusalReason;

dofc_wire_Command Cmd(uint32_t station, int64_t step, double force) {
  dofc_wire_Command c{};
  c.station = station;
  c.step = step;
  c.sample_step = step;
  c.force = force;
  return c;
}

TEST(ReasonName, EveryReasonHasItsOwnName) {
  std::set<std::string> names;
  for (int i = 0; i < kRefusalReasonCount; ++i) {
    names.insert(ReasonName(static_cast<RefusalReason>(i)));
  }
  EXPECT_EQ(names.size(), static_cast<size_t>(kRefusalReasonCount));
  EXPECT_STREQ(ReasonName(R::kStepOutOfWindow), "step_out_of_window");
  EXPECT_STREQ(ReasonName(R::kSecondWriter), "second_writer");
}

TEST(StepWindow, IsClosedAndOverflowSafe) {
  const StepWindow w{100, 1};
  EXPECT_TRUE(w.Contains(200, 200));
  EXPECT_TRUE(w.Contains(201, 200));
  EXPECT_FALSE(w.Contains(202, 200));
  EXPECT_TRUE(w.Contains(100, 200));
  EXPECT_FALSE(w.Contains(99, 200));
  EXPECT_FALSE(w.Contains(std::numeric_limits<int64_t>::max(), 200));
  EXPECT_FALSE(w.Contains(std::numeric_limits<int64_t>::min(), 200));
  EXPECT_FALSE(w.Contains(-1, -1));
  EXPECT_TRUE(w.Contains(5000, -1));  // no reference yet
}

TEST(WriterPins, SecondWriterIsRefusedUntilThePinnedOneIsGone) {
  std::set<dds_instance_handle_t> matched{11, 12, 13};
  WriterPins<uint32_t> pins([&](dds_instance_handle_t w) { return matched.count(w) > 0; });
  EXPECT_TRUE(pins.Admit(2, 11));
  EXPECT_TRUE(pins.Admit(9, 12));   // another key, another writer
  EXPECT_FALSE(pins.Admit(2, 13));  // a second writer for station 2
  EXPECT_TRUE(pins.Admit(2, 11));
  matched.erase(11);  // the pinned writer left: a restarted node takes over
  EXPECT_TRUE(pins.Admit(2, 13));
  EXPECT_EQ(pins.Pinned(2), 13u);
  EXPECT_FALSE(pins.Admit(2, 11));  // 13 is still matched
  EXPECT_EQ(pins.Pinned(9), 12u);
  pins.Release(9);
  EXPECT_TRUE(pins.Admit(9, 11));
}

TEST(WriterPins, ASilentPinnedWriterCountsAsGone) {
  WriterPins<uint32_t> pins({}, /*stale_after=*/100);
  EXPECT_TRUE(pins.Admit(2, 11, 0));
  EXPECT_TRUE(pins.Admit(2, 11, 50));
  EXPECT_FALSE(pins.Admit(2, 13, 150));  // 11 silent for 100 steps: still pinned
  EXPECT_TRUE(pins.Admit(2, 13, 151));   // 101: gone, 13 takes over
  EXPECT_FALSE(pins.Admit(2, 11, 152));
}

TEST(CommandValidator, RulesInOrder) {
  CommandValidator v({2, 9}, 100.0, 100);
  EXPECT_EQ(v.Check(Cmd(2, 200, 1.0), 1, 200), R::kAccepted);
  EXPECT_EQ(v.Check(Cmd(2, 200, kNan), 1, 200), R::kNotFinite);
  EXPECT_EQ(v.Check(Cmd(2, 200, -kInf), 1, 200), R::kNotFinite);
  EXPECT_EQ(v.Check(Cmd(999, 200, kNan), 1, 200), R::kNotFinite);  // the first rule broken
  EXPECT_EQ(v.Check(Cmd(999, 200, 1.0), 1, 200), R::kUnknownStation);
  EXPECT_EQ(v.Check(Cmd(2, 200, 1e300), 1, 200), R::kForceOutOfRange);
  EXPECT_EQ(v.Check(Cmd(2, 200, 100.0), 1, 200), R::kAccepted);  // the limit itself
  EXPECT_EQ(v.Check(Cmd(2, 200, -100.5), 1, 200), R::kForceOutOfRange);
  EXPECT_EQ(v.Check(Cmd(2, 1000000000000000000, 1.0), 1, 200), R::kStepOutOfWindow);
  EXPECT_EQ(v.Check(Cmd(2, 201, 1.0), 1, 200), R::kStepOutOfWindow);  // never ahead
  EXPECT_EQ(v.Check(Cmd(2, 99, 1.0), 1, 200), R::kStepOutOfWindow);   // older than max_age
  EXPECT_EQ(v.Check(Cmd(2, 100, 1.0), 1, 200), R::kAccepted);
  dofc_wire_Command c = Cmd(2, 200, 1.0);
  c.sample_step = 201;  // data newer than the step it answers
  EXPECT_EQ(v.Check(c, 1, 200), R::kStepOutOfWindow);
  c.sample_step = -1;  // no data yet: allowed (the plant's age rule zeroes it)
  EXPECT_EQ(v.Check(c, 1, 200), R::kAccepted);
  EXPECT_EQ(v.Check(Cmd(2, 200, 1.0), 7, 200), R::kSecondWriter);
  EXPECT_EQ(v.Check(Cmd(9, 200, 1.0), 7, 200), R::kAccepted);  // pins station 9 to writer 7
  EXPECT_EQ(v.Check(Cmd(9, 200, 1.0), 1, 200), R::kSecondWriter);
}

// Before the plant's step 0 no command answers a sample: the validator refuses every one, and
// none pins its writer. (A plain intruder's command that arrived before step 0 used to pass,
// pin station 2 to it and act at steps 0 and 1, 777 N, while sa-2 was refused as a second
// writer: the secure test's control run tripped its interlock.)
TEST(CommandValidator, NothingIsAcceptedOrPinnedBeforeStepZero) {
  CommandValidator v({2, 9}, 1000.0, 100);
  const int64_t far = int64_t{1} << 40;
  EXPECT_EQ(v.Check(Cmd(2, far, 777.0), 7, -1), R::kStepOutOfWindow);
  EXPECT_EQ(v.Check(Cmd(2, 0, 1.0), 7, -1), R::kStepOutOfWindow);
  EXPECT_EQ(v.Check(Cmd(2, 0, 1.0), 1, 0), R::kAccepted);  // the pair's answer to step 0
  EXPECT_EQ(v.Check(Cmd(2, 0, 1.0), 7, 0), R::kSecondWriter);
  EXPECT_EQ(v.Check(Cmd(2, far, 777.0), 7, 0), R::kStepOutOfWindow);
}

TEST(MeasurementValidator, OnlyTheEpochsStationsInTheWindowFromTheirWriter) {
  MeasurementValidator v(100);
  dofc_wire_Measurement m{};
  m.station = 9;
  m.step = 201;
  m.sample_step = 201;
  EXPECT_EQ(v.Check(m, 1, 200), R::kNotInEpoch);  // no epoch yet
  v.SetEpochStations({2}, {9});                   // 9 in the pending epoch
  EXPECT_EQ(v.Check(m, 1, 200), R::kAccepted);    // one step ahead
  m.step = 202;
  EXPECT_EQ(v.Check(m, 1, 200), R::kStepOutOfWindow);
  m.step = 1000000000000000000;
  EXPECT_EQ(v.Check(m, 1, 200), R::kStepOutOfWindow);
  m.step = 200;
  m.sample_step = 201;  // data newer than the step it was published in
  EXPECT_EQ(v.Check(m, 1, 200), R::kStepOutOfWindow);
  m.sample_step = 200;
  m.rate = kNan;
  EXPECT_EQ(v.Check(m, 1, 200), R::kNotFinite);
  m.rate = 0.0;
  m.displacement = kInf;
  EXPECT_EQ(v.Check(m, 1, 200), R::kNotFinite);
  m.displacement = 0.0;
  EXPECT_EQ(v.Check(m, 2, 200), R::kSecondWriter);
  m.station = 5;
  EXPECT_EQ(v.Check(m, 3, 200), R::kNotInEpoch);
}

// Before the pair's own first sensor sample (k = -1): a peer's measurement of step 0 is in the
// window, one stamped far ahead is refused and pins nothing.
TEST(MeasurementValidator, BeforeTheFirstSampleOnlyStepZero) {
  MeasurementValidator v(100);
  v.SetEpochStations({2, 9}, {});
  dofc_wire_Measurement m{};
  m.station = 9;
  m.step = int64_t{1} << 40;
  m.sample_step = m.step;
  EXPECT_EQ(v.Check(m, 7, -1), R::kStepOutOfWindow);
  m.step = 1;
  m.sample_step = 1;
  EXPECT_EQ(v.Check(m, 7, -1), R::kStepOutOfWindow);
  m.step = 0;
  m.sample_step = 0;
  EXPECT_EQ(v.Check(m, 1, -1), R::kAccepted);  // pins station 9 to writer 1, not 7
  EXPECT_EQ(v.Check(m, 7, 0), R::kSecondWriter);
}

TEST(SensorValidator, FollowsTheAcceptedStepsOfOneWriter) {
  SensorValidator lockstep(2, 100, /*lockstep=*/true);
  dofc_wire_SensorSample s{};
  s.station = 2;
  s.step = 500;  // a restarted pair joins a running plant
  EXPECT_EQ(lockstep.Check(s, 1), R::kAccepted);
  s.step = 502;
  EXPECT_EQ(lockstep.Check(s, 1), R::kStepOutOfWindow);
  s.step = 501;
  EXPECT_EQ(lockstep.Check(s, 1), R::kAccepted);
  s.step = 502;
  EXPECT_EQ(lockstep.Check(s, 2), R::kSecondWriter);
  s.rate = kNan;
  EXPECT_EQ(lockstep.Check(s, 1), R::kNotFinite);
  s.rate = 0.0;
  s.station = 9;
  EXPECT_EQ(lockstep.Check(s, 1), R::kUnknownStation);

  SensorValidator realtime(2, 100, /*lockstep=*/false);
  s.station = 2;
  s.step = 10;
  EXPECT_EQ(realtime.Check(s, 1), R::kAccepted);
  s.step = 5000;  // a stalled pair sees the plant's clock jump
  EXPECT_EQ(realtime.Check(s, 1), R::kAccepted);
  s.step = 1000000000000000000;
  EXPECT_EQ(realtime.Check(s, 1), R::kStepOutOfWindow);
}

TEST(StatusValidator, ANamesStateCountsOnlyFromItsPinnedWriter) {
  StatusValidator v;
  dofc_wire_NodeStatus s{};
  EXPECT_EQ(v.Check(s, 1), R::kInvalidValue);  // empty name
  std::snprintf(s.name, sizeof s.name, "plant");
  s.state = dofc_wire_NODE_RUNNING;
  EXPECT_EQ(v.Check(s, 1), R::kAccepted);
  s.state = dofc_wire_NODE_DONE;
  EXPECT_EQ(v.Check(s, 2), R::kSecondWriter);
  EXPECT_EQ(v.Check(s, 1), R::kAccepted);
  // A dispose by another writer releases nothing; the pinned writer's own (liveliness lost)
  // lets the restarted node's writer in.
  v.NotAlive(s, 2);
  EXPECT_EQ(v.Check(s, 2), R::kSecondWriter);
  v.NotAlive(s, 1);
  EXPECT_EQ(v.Check(s, 2), R::kAccepted);
  EXPECT_EQ(v.Check(s, 1), R::kSecondWriter);
  const int bad_state = 77;  // not a NodeState (as a forged sample could carry)
  std::memcpy(&s.state, &bad_state, sizeof bad_state);
  EXPECT_EQ(v.Check(s, 2), R::kInvalidValue);
}

// NodeStatus.progress is network input too: the launcher's progress line and crash schedule
// follow it, so a forged NaN or negative figure is refused before anyone acts on it.
TEST(StatusValidator, ProgressMustBeFiniteAndNonNegative) {
  dofc_wire_NodeStatus s{};
  std::snprintf(s.name, sizeof s.name, "plant");
  s.state = dofc_wire_NODE_RUNNING;
  s.progress = {.latency_p50_us = 850.0,
                .latency_p99_us = 1900.0,
                .latency_samples = 40,
                .late = 2,
                .missing = 1,
                .energy = 0.41,
                .steps = 800};
  EXPECT_EQ(StatusValidator().Check(s, 1), R::kAccepted);
  dofc_wire_NodeStatus pair{};
  std::snprintf(pair.name, sizeof pair.name, "sa-2");
  EXPECT_EQ(StatusValidator().Check(pair, 1), R::kAccepted)
      << "all-zero progress (every status but the plant's loop ones) is valid";
  struct Case {
    const char* what;
    double dofc_wire_NodeProgress::*field;
    double value;
    RefusalReason expected;
  };
  for (const Case& c : {
           Case{"NaN p50", &dofc_wire_NodeProgress::latency_p50_us, kNan, R::kNotFinite},
           Case{"inf p99", &dofc_wire_NodeProgress::latency_p99_us, kInf, R::kNotFinite},
           Case{"NaN energy", &dofc_wire_NodeProgress::energy, kNan, R::kNotFinite},
           Case{"-inf energy", &dofc_wire_NodeProgress::energy, -kInf, R::kNotFinite},
           Case{"negative p50", &dofc_wire_NodeProgress::latency_p50_us, -1.0, R::kInvalidValue},
           Case{"negative energy", &dofc_wire_NodeProgress::energy, -1e-9, R::kInvalidValue},
       }) {
    dofc_wire_NodeStatus bad = s;
    bad.progress.*c.field = c.value;
    StatusValidator v;
    const RefusalReason why = v.Check(bad, 1);
    EXPECT_EQ(why, c.expected) << c.what << ": " << ReasonName(why);
    // A refused sample pins nothing: the plant's real writer is still admitted.
    EXPECT_EQ(v.Check(s, 2), R::kAccepted) << c.what;
  }
  dofc_wire_NodeStatus bad = s;
  bad.progress.steps = -1;
  EXPECT_EQ(StatusValidator().Check(bad, 1), R::kInvalidValue);
  EXPECT_STREQ(ReasonName(R::kNotFinite), "not_finite");
  EXPECT_STREQ(ReasonName(R::kInvalidValue), "invalid_value");
}

TEST(RefusalLog, CountsByTopicReasonAndWriter) {
  RefusalLog log;
  log.Count("dofc/command", R::kNotFinite, 0, 5);
  log.Count("dofc/command", R::kNotFinite, 0, 5);
  log.Count("dofc/command", R::kSecondWriter, 0, 6);
  log.Count("dofc/status", R::kSecondWriter, 0, 6);
  log.Count("dofc/status", R::kAccepted, 0, 6);  // not a refusal
  EXPECT_EQ(log.total(), 4u);
  EXPECT_EQ(log.count("dofc/command", R::kNotFinite), 2u);
  EXPECT_EQ(log.Json(), nlohmann::json::parse(R"({"dofc/command": {"not_finite": 2,
      "second_writer": 1}, "dofc/status": {"second_writer": 1}})"));
  const nlohmann::json w = log.WritersJson();
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0]["writer"], "handle 5");
  EXPECT_EQ(w[0]["count"], 2);
  EXPECT_EQ(RefusalLog().Json(), nlohmann::json::object());
}

}  // namespace
}  // namespace dofc::transport
