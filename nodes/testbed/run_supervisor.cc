#include "testbed/run_supervisor.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>
#include <utility>

#include "testbed/node_common.hpp"
#include "transport/node_names.hpp"
#include "transport/refusal_log.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using nlohmann::json;

std::vector<std::string> With(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace

RunSupervisor::RunSupervisor(const LauncherOptions& o, const RunModel& model,
                             const LaunchPlan& launch, const RunHosts& hosts,
                             const std::atomic<int>& signal)
    : o_(o),
      model_(model),
      launch_(launch),
      hosts_(hosts),
      signal_(signal),
      join_{"--domain", std::to_string(launch.domain), "--partition", launch.partition},
      loop_flags_{"--max-age", std::to_string(model.max_age_steps())},
      // The crash schedule follows the plant's step through its status samples.
      crashes_(model.network.crashes, model.rate_hz),
      cuts_(model.network.link_cuts, model.rate_hz) {
  if (model.network.xmit_loss > 0.0) {
    join_.insert(join_.end(), {"--xmit-loss", fmt::format("{}", model.network.xmit_loss)});
  }
  if (!launch.plan.empty()) {
    loop_flags_.insert(loop_flags_.end(), {"--faults", launch.faults.string()});
  }
  hosts.Configure(group_);
}

RunSupervisor::~RunSupervisor() = default;

// The dofc binary, `argv`, then the node's join flags: security material, and its own address
// and the unicast peers in netns mode.
std::vector<std::string> RunSupervisor::Args(const std::string& node,
                                             std::vector<std::string> argv) const {
  argv.insert(argv.begin(), o_.self);
  const auto j = hosts_.JoinFlags(join_, node);
  argv.insert(argv.end(), j.begin(), j.end());
  return argv;
}

void RunSupervisor::SpawnNode(const std::string& name, std::vector<std::string> argv) {
  argv_of_[name] = argv;
  group_.Spawn(name, argv, (launch_.out / (name + ".log")).string());
}

void RunSupervisor::Spawn() {
  const std::string out = launch_.out.string();
  const bool recorder_on = recorder::SpawnRecorder(
      group_, o_.self, out,
      launch_.recording.disabled ? join_ : hosts_.JoinFlags(join_, transport::kRecorderNode),
      model_.design.stations.size(), launch_.recording);
  const std::vector<std::string> expect_recorder =
      recorder_on ? std::vector<std::string>{"--expect-recorder"} : std::vector<std::string>{};
  // The run's resolved mode, rate and duration, as the plant gets them (flags win over the
  // scenario in every node).
  SpawnNode(transport::kCoordinatorNode,
            Args(transport::kCoordinatorNode,
                 With({"coordinator", "--scenario", launch_.scenario_arg, "--out", out, "--mode",
                       launch_.mode, "--rate", fmt::format("{}", model_.rate_hz), "--duration",
                       fmt::format("{}", model_.duration_s)},
                      o_.allow_unstable ? std::vector<std::string>{"--allow-unstable"}
                                        : std::vector<std::string>{})));
  // Realtime pairs wait for peers at most 40 % of a period; lockstep ones wait on arrivals.
  const double peer_deadline_s =
      model_.mode == ClockMode::kRealtime ? std::max(0.4 / model_.rate_hz, 0.0005) : 0.2;
  // Each pair subscribes to its neighbours in the design's communication graph only.
  for (int s : model_.design.stations) {
    const std::string name = transport::PairNodeName(s);
    const std::vector<int> listen = model_.ListenTo(s);
    SpawnNode(name, Args(name, With({"sa", "--station", std::to_string(s), "--mode", launch_.mode,
                                     "--out", out, "--peer-deadline",
                                     fmt::format("{}", peer_deadline_s), "--listen-to",
                                     listen.empty() ? std::string("none")
                                                    : fmt::format("{}", fmt::join(listen, ","))},
                                    With(loop_flags_, expect_recorder))));
  }
  SpawnNode(
      transport::kPlantNode,
      Args(transport::kPlantNode,
           With({"plant", "--scenario", launch_.scenario_arg, "--mode", launch_.mode, "--rate",
                 fmt::format("{}", model_.rate_hz), "--duration",
                 fmt::format("{}", model_.duration_s), "--out", out, "--watchdog",
                 fmt::format("{}", o_.watchdog_s)},
                With(With(loop_flags_, expect_recorder),
                     o_.schedule.empty() ? std::vector<std::string>{}
                                         : std::vector<std::string>{"--schedule", o_.schedule}))));
  json pids = json::array();
  for (const auto& c : group_.children()) pids.push_back({{"name", c.name}, {"pid", c.pid}});
  std::ofstream(launch_.out / "nodes.json") << pids.dump(2) << '\n';
  std::cerr << fmt::format(
      "dofc testbed: {} {} Hz for {} s, {} processes{}{}, domain {} "
      "partition {}, logs in {}\n",
      launch_.mode, model_.rate_hz, model_.duration_s, group_.children().size(),
      hosts_.netns() ? fmt::format(" in network namespaces on {} ({}/26)", hosts_.hosts()->Bridge(),
                                   hosts_.hosts()->BridgeAddress())
                     : "",
      hosts_.secure() ? ", DDS Security on" : "", launch_.domain, launch_.partition, out);
}

// The launcher's participant and the validated status reader the schedules and the progress
// line follow.
void RunSupervisor::StartWatcher() {
  JoinOptions jo;
  jo.domain_id = launch_.domain;
  jo.partition = launch_.partition;
  hosts_.ConfigureLauncher(jo);
  watcher_ = std::make_unique<transport::Participant>(jo.transport(transport::kLauncherNode));
  // A deeper history than the writers' 1 per node name (StatusReaderQos): it takes
  // everything at each poll.
  plant_status_ = std::make_unique<transport::Reader<dofc_wire_NodeStatus>>(*watcher_);
  status_members_ = std::make_unique<transport::RunMembership>(
      transport::RunMembership::ForReader(plant_status_->handle(), MembershipKey(*watcher_)));
  status_check_ = std::make_unique<transport::StatusValidator>(MatchedBy(plant_status_->handle()));
}

// Only the run's own plant drives crashes, cuts and progress: a writer of the run
// (RunMembership) whose sample passes the status checks (StatusValidator: the name's pinned
// writer; finite, non-negative progress).
void RunSupervisor::TakePlantStatuses(Progress& progress) {
  plant_status_->TakeWithInfo(statuses_, 64);
  for (const auto& [st, info] : statuses_) {
    if (status_members_->Check(info.publication_handle) != transport::RefusalReason::kAccepted) {
      continue;
    }
    if (!info.valid_data) {
      if (info.instance_state != DDS_IST_ALIVE)
        status_check_->NotAlive(st, info.publication_handle);
      continue;
    }
    const std::string name(st.name, strnlen(st.name, sizeof st.name));
    const transport::RefusalReason why = status_check_->Check(st, info.publication_handle);
    if (why != transport::RefusalReason::kAccepted) {
      if (name == transport::kPlantNode && !warned_refusal_) {
        warned_refusal_ = true;
        std::cerr << fmt::format(
            "dofc testbed: warning: refused a {} sample of '{}' ({}); refused samples "
            "drive neither the progress line nor the crash and link-cut schedules\n",
            transport::kStatusTopic, name, transport::ReasonName(why));
      }
      continue;
    }
    if (name == transport::kPlantNode && st.state == dofc_wire_NODE_RUNNING) {
      plant_step_ = std::max<int64_t>(plant_step_, st.step);
      // The loop's statuses carry the live figures (not the start one: steps == 0).
      if (st.progress.steps > 0) progress.Update(st.step, st.epoch, st.progress);
    }
  }
  if (plant_step_ >= 0 && !crashes_.empty()) {
    crashes_.Advance(plant_step_, group_, [&](const std::string& name) {
      group_.Spawn(name, argv_of_.at(name), (launch_.out / (name + ".log")).string());
    });
  }
  if (plant_step_ >= 0 && hosts_.netns()) cuts_.Advance(plant_step_, *hosts_.hosts());
}

RunSupervisor::End RunSupervisor::Watch(Progress& progress) {
  // Wait for the plant; the others stop when it reports DONE.
  const double budget_s = time_limit_s();
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(budget_s));
  if (!crashes_.empty() || !cuts_.empty() || o_.verbosity != Progress::Verbosity::kQuiet) {
    StartWatcher();
  }
  while (true) {
    group_.Poll();
    if (plant_status_) TakePlantStatuses(progress);
    if (!group_.Find(transport::kPlantNode)->running()) return End::kPlantExited;
    if (signal_.load() != 0) {
      // The plant ends its loop on SIGTERM and writes what it has; the report follows. The
      // plant first, as on a time-out: its last steps keep the commands the pairs sent.
      std::cerr << "dofc testbed: interrupted; stopping the plant, then the other nodes\n";
      group_.Stop(transport::kPlantNode, std::chrono::milliseconds(3000));
      return End::kInterrupted;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      // The plant first: it ends its loop on SIGTERM at a step whose commands the pairs, still
      // running, sent, writes what it has and says DONE, on which the others stop
      // (StopTheRest). Stopping all at once would leave its last steps without commands.
      std::cerr << fmt::format(
          "dofc testbed: error: the plant did not finish within the time limit of {:g} s "
          "(--time-limit); stopping it, then the other nodes (see {}/plant.log)\n",
          budget_s, launch_.out.string());
      group_.Stop(transport::kPlantNode, std::chrono::milliseconds(3000));
      return End::kTimedOut;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(plant_status_ ? 2 : 20));
  }
}

double RunSupervisor::time_limit_s() const {
  return o_.time_limit_s > 0.0
             ? o_.time_limit_s
             : DefaultTimeLimitS(model_.duration_s, model_.mode == ClockMode::kRealtime);
}

int RunSupervisor::plant_exit_code() const {
  const auto& children = group_.children();
  const auto plant = std::find_if(children.rbegin(), children.rend(),
                                  [](const auto& c) { return c.name == transport::kPlantNode; });
  return plant->exit_code;
}

void RunSupervisor::StopTheRest() {
  // The pairs and the coordinator exit on the plant's DONE; give them a moment, then stop.
  if (group_.WaitAll(std::chrono::steady_clock::now() + std::chrono::seconds(5))) return;
  for (const auto& c : group_.children()) {
    if (c.running()) stopped_.push_back(c.pid);
  }
  group_.Stop(std::chrono::milliseconds(2000));
}

}  // namespace dofc::nodes
