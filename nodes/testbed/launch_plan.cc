#include "testbed/launch_plan.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "model/input_error.hpp"
#include "runtime/realtime_priority.hpp"
#include "testbed/node_common.hpp"
#include "transport/node_names.hpp"
#include "transport/transport_options.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;

// A domain id and partition nobody else on this host uses now (two testbeds, or CI jobs, at
// once): the partition alone isolates, the domain spreads the port load.
std::pair<uint32_t, std::string> UniqueRunId() {
  std::random_device rd;
  std::mt19937_64 rng((static_cast<uint64_t>(rd()) << 32) ^ static_cast<uint64_t>(getpid()) ^
                      static_cast<uint64_t>(NowRealtimeNs()));
  const auto domain = static_cast<uint32_t>(1 + rng() % 200);
  return {domain, fmt::format("dofc-{}-{:08x}", getpid(), static_cast<uint32_t>(rng()))};
}

// The directory, the scenario's copy and the scenario the nodes read.
void PrepareOutputs(const LauncherOptions& o, LaunchPlan& p) {
  p.out = o.out_dir.empty() ? fs::path(fmt::format("testbed-{}", NowRealtimeNs()))
                            : fs::path(o.out_dir);
  fs::create_directories(p.out);
  p.scenario = p.out / "scenario.pbtxt";
  if (o.scenario.empty()) {
    std::ofstream(p.scenario) << scenario::DefaultScenarioText();
  } else {
    fs::copy_file(o.scenario, p.scenario, fs::copy_options::overwrite_existing);
  }
  // Matrix Market paths are relative to the original scenario: run from its copy only when
  // self-contained; otherwise point the nodes at the original.
  p.scenario_arg = o.scenario.empty() ? p.scenario.string() : fs::absolute(o.scenario).string();
}

// The fault plan (validated, in faults.json) and the prediction with its constant delays
// (loss and jitter are not in it), once.
void PrepareFaults(const LauncherOptions& o, const RunModel& model, LaunchPlan& p) {
  p.plan = model.network.plan;
  p.plan.rules.insert(p.plan.rules.end(), o.extra_rules.begin(), o.extra_rules.end());
  try {
    transport::ValidateFaultPlan(p.plan);
  } catch (const std::invalid_argument& e) {
    throw model::InputError(e.what());
  }
  p.faults = p.out / "faults.json";
  if (!p.plan.empty())
    std::ofstream(p.faults) << transport::FaultPlanToJson(p.plan).dump(2) << '\n';
  p.delays = LoopDelays(p.plan, model.design.stations, /*ignore_random=*/true);
  p.predicted = design::PredictSampledLoop(model.MakePlant(), model.design.gains, p.delays,
                                           model.max_age_steps());
  if (!p.predicted.stable() && p.predicted.delay_steps > 0) {
    std::cerr << fmt::format(
        "dofc testbed: note: with the injected delays (up to {} periods) the sampled loop is "
        "predicted unstable (spectral radius {:.4g}); the plant interlock will stop a "
        "divergence\n",
        p.predicted.delay_steps, p.predicted.spectral_radius);
  }
}

// DOFC_RT_PRIORITY and DOFC_REACTION, inherited by every node (only the plant and the pairs
// act on them); a bad reaction is refused here, before any process starts, rather than by
// every node.
runtime::DataListener::Reaction PrepareEnvironment(const LauncherOptions& o) {
  if (o.rt_priority > 0) {
    setenv(runtime::RealtimePriority::kVariable, std::to_string(o.rt_priority).c_str(), 1);
  } else {
    unsetenv(runtime::RealtimePriority::kVariable);
  }
  if (!o.reaction.empty()) setenv(runtime::DataListener::kVariable, o.reaction.c_str(), 1);
  try {
    return runtime::DataListener::FromEnvironment();
  } catch (const std::invalid_argument& e) {
    throw model::InputError(fmt::format(
        "dofc testbed run: {}; unset it, or choose with --reaction listener|waitset", e.what()));
  }
}

}  // namespace

LaunchPlan PrepareLaunch(const LauncherOptions& o, const RunModel& model) {
  LaunchPlan p;
  PrepareOutputs(o, p);
  PrepareFaults(o, model, p);
  std::tie(p.domain, p.partition) = UniqueRunId();
  if (o.domain_id >= 0) {
    if (o.domain_id > static_cast<int>(transport::kMaxDomainId)) {
      throw model::InputError(fmt::format("dofc testbed run --domain {}: expected 0..{}",
                                          o.domain_id, transport::kMaxDomainId));
    }
    p.domain = static_cast<uint32_t>(o.domain_id);
  }
  p.mode = model.mode == ClockMode::kRealtime ? "realtime" : "lockstep";
  p.reaction = PrepareEnvironment(o);
  // The recorder first (nodes/recorder/recorder_launch.hpp); the plant waits for its READY.
  p.recording =
      recorder::RecorderConfigFrom(scenario::LoadScenario(p.scenario.string()).proto().recording());
  if (!p.recording.disabled) p.node_names.push_back(transport::kRecorderNode);
  p.node_names.push_back(transport::kCoordinatorNode);
  for (int s : model.design.stations) p.node_names.push_back(transport::PairNodeName(s));
  p.node_names.push_back(transport::kPlantNode);
  if (o.hosts != "netns" && !model.network.link_cuts.empty()) {
    throw model::InputError(fmt::format(
        "{}: network.link_cut cuts a physical link, which needs 'dofc testbed run --hosts "
        "netns'; on loopback use a network.partition (the same cut by the fault injector)",
        model.network.link_cuts.front().origin));
  }
  return p;
}

}  // namespace dofc::nodes
