#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "testbed/launch_plan.hpp"
#include "testbed/launcher.hpp"
#include "testbed/process_group.hpp"
#include "testbed/progress.hpp"
#include "testbed/run_hosts.hpp"
#include "testbed/run_model.hpp"
#include "testbed/run_supervisor.hpp"
#include "transport/fault_plan.hpp"

namespace dofc::nodes {

/// The node processes that died on their own with a non-zero exit code, and were neither
/// killed by the crash schedule (`crash_events`: the first c processes of a node with c
/// crashes sent) nor stopped by the launcher after the run (`stopped`: their pids); in the
/// order of `children`.
std::vector<ProcessGroup::Child> UnplannedDeaths(const std::vector<ProcessGroup::Child>& children,
                                                 const nlohmann::json& crash_events,
                                                 const std::vector<pid_t>& stopped);

/// Of the unplanned deaths, those that fail the run: none of an interrupted run (it stopped
/// every node), and not the plant's own stop on an interlock trip (exit 4, the verdict's
/// business) or a full disk.
std::vector<ProcessGroup::Child> UnplannedFailures(const std::vector<ProcessGroup::Child>& deaths,
                                                   bool interrupted, bool disk_full);

/// Whether the plant left nothing to report from: no trajectory.csv or plant.json
/// (`outputs` false), or, in a run neither interrupted nor stopped by a full disk, an exit
/// other than 0 and 4 (kExitInterlocked).
bool PlantFailedWithoutOutputs(bool outputs, bool interrupted, bool disk_full, int plant_exit);

/// The exit code a reported run's verdict gives: kExitFailure on a full disk; `interrupt_exit`
/// (130 or 143) when interrupted or when the verdict `observed` is "interrupted";
/// kExitInterlocked when it is "diverged" or "interlocked"; else kExitOk. (A node's unplanned
/// death then turns kExitOk into kExitFailure.)
int VerdictExitCode(bool disk_full, bool interrupted, const std::string& observed,
                    int interrupt_exit);

/// report.json `fault_windows`: the plan's rules limited in time ({what: "rule <origin>",
/// start_s, end_s or null}) and its partitions ({what: "partition a,b", start_s, end_s}).
nlohmann::json FaultWindows(const transport::FaultPlan& plan);

/// `dofc testbed run`'s report, once the nodes have exited: reads plant.json and the
/// trajectory, writes report.json (also when the plant left no outputs: the nodes and the
/// verdict) and report.html, says on stderr what failed, prints the summary unless quiet, and
/// returns the run's exit code.
class RunReporter {
 public:
  /// @param options, model, launch, hosts, described, signal must outlive the reporter;
  ///   `described` is RunHosts::Describe's, `signal` the launcher's SIGINT/SIGTERM flag.
  RunReporter(const LauncherOptions& options, const RunModel& model, const LaunchPlan& launch,
              const RunHosts& hosts, const nlohmann::json& described,
              const std::atomic<int>& signal);

  /// Reports the run the supervisor watched, as its watch ended: kInterrupted (a signal) and
  /// kTimedOut (the time limit) report what ran before the nodes were stopped, with the verdict
  /// "interrupted" and, timed out, a reason that names the limit. Returns the exit code
  /// (VerdictExitCode, or kExitFailure for an unplanned death or a time-out; kExitFailure or
  /// the interrupt's when the plant left no outputs).
  /// @throws SummaryError if plant.json is there but damaged.
  int Report(const RunSupervisor& supervisor, RunSupervisor::End end, Progress& progress);

  /// 143 after SIGTERM, else 130.
  int InterruptExit() const;

 private:
  int ReportFailedStart(const RunSupervisor& supervisor, bool interrupted, bool timed_out,
                        int plant_exit);

  const LauncherOptions& o_;
  const RunModel& model_;
  const LaunchPlan& launch_;
  const RunHosts& hosts_;
  const nlohmann::json& described_;
  const std::atomic<int>& signal_;
};

}  // namespace dofc::nodes
