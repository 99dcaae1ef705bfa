// The plant's start gate (which nodes said READY, what the others last said), without DDS.
#include "testbed/start_gate.hpp"

#include <gtest/gtest.h>

namespace dofc::nodes {
namespace {

TEST(StartGate, OpensOnceEveryExpectedNodeSaidReady) {
  StartGate gate({"coordinator", "sa-2", "sa-9"});
  EXPECT_FALSE(gate.open());
  EXPECT_FALSE(gate.Observe("sa-2", dofc_wire_NODE_STARTING, "waiting for gain row"));
  EXPECT_FALSE(gate.Observe("sa-2", dofc_wire_NODE_READY, "gain row received"));
  EXPECT_FALSE(gate.Observe("coordinator", dofc_wire_NODE_READY, "epoch 1"));
  EXPECT_FALSE(gate.open());
  // A node the gate does not wait for neither opens it nor shows in what is missing.
  EXPECT_FALSE(gate.Observe("recorder", dofc_wire_NODE_READY, "matched"));
  EXPECT_FALSE(gate.Observe("sa-5", dofc_wire_NODE_FAILED, "no gain row"));
  EXPECT_FALSE(gate.open());
  EXPECT_EQ(gate.Missing(), " sa-9 (no status seen)");
  EXPECT_FALSE(gate.Observe("sa-9", dofc_wire_NODE_READY, "inactive in this epoch"));
  EXPECT_TRUE(gate.open());
  EXPECT_EQ(gate.Missing(), "");
  // READY stays counted whatever the node says later.
  EXPECT_FALSE(gate.Observe("sa-9", dofc_wire_NODE_RUNNING, "epoch switched"));
  EXPECT_TRUE(gate.open());
}

TEST(StartGate, MissingNamesEachNodeNotReadyWithWhatItLastSaid) {
  StartGate gate({"coordinator", "recorder", "sa-10", "sa-3"});
  gate.Observe("sa-3", dofc_wire_NODE_STARTING, "waiting for gain row");
  gate.Observe("coordinator", dofc_wire_NODE_STARTING, "designing");
  gate.Observe("coordinator", dofc_wire_NODE_STARTING, "publishing epoch 1");
  gate.Observe("sa-10", dofc_wire_NODE_READY, "gain row received");
  // In name order, the last detail of each.
  EXPECT_EQ(gate.Missing(),
            " coordinator (last said: \"publishing epoch 1\") recorder (no status seen)"
            " sa-3 (last said: \"waiting for gain row\")");
}

TEST(StartGate, AnExpectedNodesFailureFailsTheGate) {
  StartGate gate({"coordinator", "sa-2"});
  EXPECT_TRUE(gate.Observe("sa-2", dofc_wire_NODE_FAILED, "no gain row"));
  EXPECT_FALSE(gate.open());
  EXPECT_EQ(gate.Missing(), " coordinator (no status seen) sa-2 (last said: \"no gain row\")");
  // Even after READY: a node that fails before the gate opened fails it.
  StartGate late({"sa-2"});
  late.Observe("sa-2", dofc_wire_NODE_READY, "gain row received");
  EXPECT_TRUE(late.Observe("sa-2", dofc_wire_NODE_FAILED, "crashed"));
}

}  // namespace
}  // namespace dofc::nodes
