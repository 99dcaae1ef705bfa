#pragma once

#include <sys/types.h>

#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "testbed/crash_schedule.hpp"
#include "testbed/launch_plan.hpp"
#include "testbed/launcher.hpp"
#include "testbed/link_cut_schedule.hpp"
#include "testbed/process_group.hpp"
#include "testbed/progress.hpp"
#include "testbed/run_hosts.hpp"
#include "testbed/run_model.hpp"
#include "transport/endpoint.hpp"
#include "transport/participant.hpp"
#include "transport/run_membership.hpp"
#include "transport/status_validator.hpp"

namespace dofc::nodes {

/// The testbed's child processes: starts the nodes of a launch (the recorder, the
/// coordinator, one `sa` per station, the plant) in one process group, watches them until the
/// plant exits, and stops the rest. While watching it follows the plant's step through its
/// (validated) status samples, which drive the scenario's crash schedule (kill and restart),
/// its link cuts (netns) and the live progress line; it never acts on a refused sample.
class RunSupervisor {
 public:
  /// How watching ended.
  enum class End {
    kPlantExited,  ///< The plant's process exited.
    kInterrupted,  ///< SIGINT or SIGTERM: the plant was stopped (3 s grace).
    kTimedOut,     ///< The time limit passed: the plant was stopped (3 s grace), and said.
  };

  /// @param options, model, launch, hosts, signal must outlive the supervisor; `signal` is the
  ///   launcher's SIGINT/SIGTERM flag (the signal's number, 0: none).
  RunSupervisor(const LauncherOptions& options, const RunModel& model, const LaunchPlan& launch,
                const RunHosts& hosts, const std::atomic<int>& signal);
  ~RunSupervisor();  ///< Kills (SIGKILL) and reaps whatever still runs.
  RunSupervisor(const RunSupervisor&) = delete;
  RunSupervisor& operator=(const RunSupervisor&) = delete;

  /// Starts every node with its flags (the run's mode, rate and duration as the plant gets
  /// them; join flags per host), each logging to out/<name>.log, writes out/nodes.json and
  /// says on stderr what runs where.
  /// @throws std::runtime_error if a process cannot be started (ProcessGroup::Spawn).
  void Spawn();

  /// Polls the processes until the plant's exits, a signal, or time_limit_s() passes;
  /// `progress` shows the plant's live figures. Precondition: Spawn ran.
  /// @throws transport::TransportError if the status watcher cannot join the run.
  End Watch(Progress& progress);

  /// After the plant exited: gives the others 5 s to exit on its DONE, then stops those still
  /// running (2 s grace) and remembers their pids (stopped()).
  void StopTheRest();

  /// The run's wall-clock limit [s]: LauncherOptions::time_limit_s, or DefaultTimeLimitS.
  double time_limit_s() const;

  const ProcessGroup& group() const { return group_; }
  /// The exit code of the plant's (last) process; -1 while it runs. Precondition: Spawn ran.
  int plant_exit_code() const;
  /// The nodes StopTheRest had to stop (their exits are not failures).
  const std::vector<pid_t>& stopped() const { return stopped_; }
  /// What the crash schedule did (report.json `faults`).
  const nlohmann::json& crash_events() const { return crashes_.events(); }
  /// What the link cuts did (appended to report.json `faults`).
  const nlohmann::json& cut_events() const { return cuts_.events(); }

 private:
  void SpawnNode(const std::string& name, std::vector<std::string> argv);
  std::vector<std::string> Args(const std::string& node, std::vector<std::string> argv) const;
  void StartWatcher();
  void TakePlantStatuses(Progress& progress);

  const LauncherOptions& o_;
  const RunModel& model_;
  const LaunchPlan& launch_;
  const RunHosts& hosts_;
  const std::atomic<int>& signal_;
  std::vector<std::string> join_;        // --domain, --partition (and --xmit-loss)
  std::vector<std::string> loop_flags_;  // the plant's and the pairs': --max-age, --faults
  ProcessGroup group_;
  std::map<std::string, std::vector<std::string>> argv_of_;  // for restarts
  CrashSchedule crashes_;
  // The launcher's own participant, only when something follows the plant's step.
  std::unique_ptr<transport::Participant> watcher_;
  std::unique_ptr<transport::Reader<dofc_wire_NodeStatus>> plant_status_;
  std::unique_ptr<transport::RunMembership> status_members_;
  std::unique_ptr<transport::StatusValidator> status_check_;
  bool warned_refusal_ = false;  // a refused plant status is reported once
  LinkCutSchedule cuts_;
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> statuses_;
  int64_t plant_step_ = -1;
  std::vector<pid_t> stopped_;
};

}  // namespace dofc::nodes
