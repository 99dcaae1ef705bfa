// The coordinator's view of which pairs are down (its failover input), without DDS.
#include "testbed/pair_health.hpp"

#include <gtest/gtest.h>

namespace dofc::nodes {
namespace {

using Event = PairHealth::Event;
constexpr auto kAlive = DDS_IST_ALIVE;
constexpr auto kNoWriters = DDS_IST_NOT_ALIVE_NO_WRITERS;

Event Valid(PairHealth& h, int station, dofc_wire_NodeState state) {
  return h.Observe(station, true, state, kAlive);
}
Event Gone(PairHealth& h, int station, dds_instance_state_t why = kNoWriters) {
  return h.Observe(station, false, dofc_wire_NODE_STARTING, why);
}

TEST(PairHealth, ADeadOrFailedPairIsDownUntilItIsReadyAgain) {
  PairHealth h({5, 2, 9});
  EXPECT_EQ(Valid(h, 2, dofc_wire_NODE_RUNNING), Event::kNone);
  EXPECT_EQ(Gone(h, 2), Event::kLost);  // killed: its status instance has no writer left
  EXPECT_EQ(Gone(h, 2, DDS_IST_NOT_ALIVE_DISPOSED), Event::kNone);  // already down
  EXPECT_EQ(Valid(h, 9, dofc_wire_NODE_FAILED), Event::kFailed);
  EXPECT_EQ(Valid(h, 9, dofc_wire_NODE_FAILED), Event::kNone);
  EXPECT_EQ(h.Live(), (std::vector<int>{5}));  // the constructor's order
  EXPECT_EQ(h.down(), (std::set<int>{2, 9}));
  EXPECT_EQ(Valid(h, 2, dofc_wire_NODE_STARTING), Event::kNone);  // restarting: not yet
  EXPECT_EQ(Valid(h, 2, dofc_wire_NODE_READY), Event::kBack);
  EXPECT_EQ(Valid(h, 2, dofc_wire_NODE_RUNNING), Event::kNone);
  EXPECT_EQ(h.Live(), (std::vector<int>{5, 2}));
  // An invalid sample of a live instance (e.g. an unregister of one of two writers) is not a
  // loss, and other nodes' stations are not the coordinator's business.
  EXPECT_EQ(Gone(h, 5, kAlive), Event::kNone);
  EXPECT_EQ(Gone(h, 7), Event::kNone);
  EXPECT_EQ(Valid(h, 0, dofc_wire_NODE_FAILED), Event::kNone);
  EXPECT_EQ(h.down(), (std::set<int>{9}));
}

TEST(PairHealth, APairThatFinishedTheRunIsNotLostWhenItsProcessExits) {
  // The end of a run: each pair reports DONE and exits; its exit may reach the coordinator
  // before the plant's DONE does. That is no failure, and no failover epoch may follow.
  PairHealth h({3, 4});
  EXPECT_EQ(Valid(h, 3, dofc_wire_NODE_RUNNING), Event::kNone);
  EXPECT_EQ(Valid(h, 3, dofc_wire_NODE_DONE), Event::kNone);
  EXPECT_EQ(Gone(h, 3), Event::kNone);
  EXPECT_TRUE(h.down().empty());
  // A pair restarted after DONE (a new process under the same name) is watched again.
  EXPECT_EQ(Valid(h, 3, dofc_wire_NODE_READY), Event::kNone);
  EXPECT_EQ(Gone(h, 3), Event::kLost);
  // FAILED after DONE is a failure.
  EXPECT_EQ(Valid(h, 4, dofc_wire_NODE_DONE), Event::kNone);
  EXPECT_EQ(Valid(h, 4, dofc_wire_NODE_FAILED), Event::kFailed);
  EXPECT_EQ(h.down(), (std::set<int>{3, 4}));
}

}  // namespace
}  // namespace dofc::nodes
