#pragma once

#include <string>

#include "testbed/node_common.hpp"

namespace dofc::nodes {

struct CoordinatorNodeOptions {
  JoinOptions join;
  std::string scenario;  ///< Empty: the embedded Ex. 2.1.
  std::string out_dir;   ///< coordinator.json (epochs) goes here; empty: none.
  /// Overrides of the scenario's run, as the launcher gives them to every node: "" / 0 keep
  /// the scenario's (the rate sets the plant-step estimate of a new epoch's activation).
  std::string mode;
  double rate_hz = 0.0;     ///< [Hz]
  double duration_s = 0.0;  ///< [s]
  /// Steps ahead of the plant's estimated step at which a new epoch activates, as run time [s]:
  /// after a failure (rows must reach every pair first) ... Default 0.05.
  double failover_margin_s = 0.05;
  /// ... and after a pair came back (its readers must also be matched). Default 0.2.
  double restore_margin_s = 0.2;
  /// Distribute the gains even when the certificate fails (`testbed run --allow-unstable`).
  bool allow_unstable = false;
};

/// Designs the gains from the scenario, refuses to distribute them unless the certificate holds
/// (exit 3), and publishes one GainRow per pair (epoch 1, active from step 0). Then watches the
/// pairs' liveliness (dofc/status): when pairs stop, it distributes the gains designed for the
/// surviving stations (the single-failure contingencies are precomputed) under a new epoch,
/// with an empty row for each stopped pair; when they are back (READY), the full design
/// returns under a further epoch. Every new epoch activates at a common future step.
int RunCoordinatorNode(const CoordinatorNodeOptions& options);

}  // namespace dofc::nodes
