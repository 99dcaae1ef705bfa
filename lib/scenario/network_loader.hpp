#pragma once

#include <optional>
#include <string>
#include <vector>

#include "scenario/scenario_loader.hpp"
#include "transport/fault_plan.hpp"

namespace dofc::scenario {

/// A scheduled SIGKILL of a node (launcher's business), restarted at restart_s if given.
struct CrashSpec {
  std::string node;
  double at_s = 0.0;                ///< Run time [s] (steps / rate).
  std::optional<double> restart_s;  ///< Run time of the restart, > at_s.
  std::string origin;               ///< "file:line".
};

/// A scheduled physical link cut of one node (launcher's business, --hosts netns only).
struct LinkCutSpec {
  std::string node;
  double start_s = 0.0;  ///< Run time [s] the link goes down.
  double end_s = 0.0;    ///< Run time [s] it comes back, > start_s.
  std::string origin;    ///< "file:line".
};

/// The scenario's `network` section, checked against the run it belongs to.
struct NetworkScenario {
  transport::FaultPlan plan;
  std::vector<CrashSpec> crashes;
  std::vector<LinkCutSpec> link_cuts;
  double xmit_loss = 0.0;       ///< Cyclone XmitLossiness fraction, domain-wide. Default 0.
  double max_data_age_s = 1.0;  ///< Nodes never use data older than this. Default 1 s.
};

/// Builds and validates the network section for a run with pairs at `stations`, clocked
/// `realtime` or lockstep at `rate_hz` for `duration_s`: every node named must exist in this
/// run (sa-<station> of a designed station), every number in range, no two rules, partitions
/// or crashes contradicting each other.
/// @throws model::InputError "file:line: network.rule[1].to = "sa-5": no pair at station 5 in
///   this run (stations 2, 9)".
NetworkScenario LoadNetwork(const LoadedScenario& scenario, const std::vector<int>& stations,
                            bool realtime, double rate_hz, double duration_s);

}  // namespace dofc::scenario
