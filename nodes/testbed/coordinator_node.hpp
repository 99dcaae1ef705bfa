#pragma once

#include <string>

#include "testbed/node_common.hpp"

namespace dofc::nodes {

struct CoordinatorNodeOptions {
  JoinOptions join;
  std::string scenario;  ///< Empty: the embedded Ex. 2.1.
};

/// Designs the gains from the scenario, refuses to distribute them unless the certificate holds
/// (exit 3), and publishes one GainRow per pair (epoch 1, active from step 0).
int RunCoordinatorNode(const CoordinatorNodeOptions& options);

}  // namespace dofc::nodes
