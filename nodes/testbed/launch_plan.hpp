#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "design/sampled_data.hpp"
#include "recorder/recorder_launch.hpp"
#include "runtime/data_listener.hpp"
#include "testbed/launcher.hpp"
#include "testbed/run_model.hpp"
#include "transport/fault_plan.hpp"

namespace dofc::nodes {

/// What `dofc testbed run` settles before any process starts: the run's directory and the
/// scenario its nodes read, the fault plan, the sampled loop's prediction with the plan's
/// constant delays, the run's DDS domain and partition, the clock mode, how the loop nodes
/// react to data, the recording, and the nodes to start.
struct LaunchPlan {
  std::filesystem::path out;       ///< The run's directory (created).
  std::filesystem::path scenario;  ///< out/scenario.pbtxt, the scenario's copy.
  /// The scenario the nodes read: the copy when self-contained (the embedded default), else
  /// the original (its Matrix Market paths are relative to it).
  std::string scenario_arg;
  transport::FaultPlan plan;     ///< The scenario's network plus the extra rules.
  std::filesystem::path faults;  ///< out/faults.json (written only if the plan is not empty).
  Eigen::MatrixXi delays;        ///< The plan's constant delays per link [periods].
  design::SampledPrediction predicted;  ///< The sampled loop with those delays.
  uint32_t domain = 0;
  std::string partition;  ///< Unique per run.
  std::string mode;       ///< "lockstep" or "realtime".
  runtime::DataListener::Reaction reaction = runtime::DataListener::Reaction::kListener;
  recorder::RecorderLaunchConfig recording;  ///< The scenario's `recording`.
  /// The recorder (unless disabled), the coordinator, the pairs, the plant.
  std::vector<std::string> node_names;
};

/// Settles the launch of `model` with `options`: creates options.out_dir (default
/// ./testbed-<time>) with scenario.pbtxt and faults.json in it, predicts the sampled loop
/// (noting on stderr when the injected delays make it unstable), picks the domain and
/// partition, and sets DOFC_RT_PRIORITY and DOFC_REACTION for the nodes to inherit.
/// @throws model::InputError for an invalid fault plan, a --domain above
///   transport::kMaxDomainId, a bad DOFC_REACTION, or a network.link_cut without --hosts
///   netns.
LaunchPlan PrepareLaunch(const LauncherOptions& options, const RunModel& model);

}  // namespace dofc::nodes
