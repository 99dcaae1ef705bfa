#pragma once

#include "testbed/node_common.hpp"

namespace dofc::nodes {

struct SaNodeOptions {
  JoinOptions join;
  int station = 0;  ///< 1-based DOF index of this pair.
  /// How long to wait for peers' measurements of step k after the own sample [s]; then
  /// hold-last (up to max_age_steps old), then leave the term out. Default 0.2.
  double peer_deadline_s = 0.2;
  int max_age_steps = 2;  ///< Oldest peer measurement used in place of a missing one.
  double gain_timeout_s = 60.0;  ///< Wait this long for the gain row.
};

/// One collocated S/A pair: forwards its sensor sample to the peers, assembles everyone's
/// measurements of step k, applies u_i = -C1_row z1 - C2_row z2 and commands the plant.
int RunSaNode(const SaNodeOptions& options);

}  // namespace dofc::nodes
