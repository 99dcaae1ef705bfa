#pragma once

#include <string>
#include <vector>

#include "testbed/progress.hpp"
#include "transport/fault_plan.hpp"

#include <string>

namespace dofc::nodes {

struct LauncherOptions {
  std::string scenario;    ///< Empty: the embedded thesis Example 2.1.
  std::string out_dir;     ///< Empty: ./testbed-<time>.
  std::string mode;        ///< "lockstep" | "realtime" | "" (scenario's).
  double rate_hz = 0.0;
  double duration_s = 0.0;
  double watchdog_s = 0.5;
  std::string self;        ///< Path of the dofc binary to start the nodes with.
  /// Fault rules added to the scenario's network section (`dofc testbed sweep`). Default none.
  std::vector<transport::LinkRule> extra_rules;
  bool quiet = false;      ///< No summary on stdout (the sweep prints its own table).
  /// Live status line on stderr: kQuiet none, kNormal (default), kVerbose more often.
  Progress::Verbosity verbosity = Progress::Verbosity::kNormal;
  std::string label;       ///< Shown in the status line. Default: the scenario's name.
  /// Where the nodes run: "loopback" (default: all on 127.0.0.1) or "netns" (each node in its
  /// own network namespace with its own address on a bridge, multicast off, unicast peers;
  /// needs root; see NetnsHosts).
  std::string hosts = "loopback";
  /// DDS Security material from `dofc security init` (every node authenticated, access
  /// controlled, commands and gains encrypted). Empty: security off.
  std::string secure_dir;
  /// DDS domain id of the run (0..232), e.g. the one a firewall or capture filter expects;
  /// -1 (default): a random one (the partition is unique per run either way).
  int domain_id = -1;
  /// Fly a design whose certificate (continuous, or the sampled loop at the run's rate without
  /// the injected delays) fails; the plant interlock still stops a divergence. Default false.
  bool allow_unstable = false;
  /// Opt-in real-time scheduling (SCHED_FIFO) of the loop's critical threads only: Cyclone's
  /// receive threads of the plant and the pairs at this + 1, the plant's loop thread at this
  /// (runtime::RealtimePriority; passed to the nodes as DOFC_RT_PRIORITY). 0 (default): off.
  /// Not permitted (no CAP_SYS_NICE): each node warns and runs without.
  int rt_priority = 0;
  /// How the plant and the pairs react to cycle data (runtime::DataListener::Reaction, passed
  /// to the nodes as DOFC_REACTION): "listener" (the cycle in Cyclone's receive thread) or
  /// "waitset" (the node's thread woken by a waitset). "" (default): the environment's
  /// DOFC_REACTION if set, otherwise listener.
  std::string reaction;
  /// Realtime: the plant's policy for a step a whole period late (StepSchedule::Policy,
  /// passed as the plant's --schedule): "catch-up" or "re-anchor"; "" (default): the plant's.
  std::string schedule;
  /// Wall-clock limit on the run [s], from the start of the nodes to the plant's exit; past it
  /// every node is stopped, report.json says how far the run got (verdict "interrupted") and
  /// the launcher exits 1. 0 (default): kDefaultTimeLimit's 90 s + duration x (2 realtime,
  /// 50 lockstep).
  double time_limit_s = 0.0;
};

/// The default of LauncherOptions::time_limit_s [s] for a run of `duration_s` simulated
/// seconds: 90 + duration x 2 in realtime, 90 + duration x 50 in lockstep.
double DefaultTimeLimitS(double duration_s, bool realtime);

/// `dofc testbed run`: validates the scenario (refusing before any process starts), starts the
/// coordinator, one `sa` per station and the plant as separate processes in one process group
/// on a domain and partition of their own, waits for the plant, stops everything, and writes
/// report.json (modes predicted vs measured, energy, loop latency, nodes) into out_dir.
int RunTestbed(const LauncherOptions& options);

/// `dofc simulate`: the same sampled-data loop offline, in one process; writes the
/// trajectory.csv a lockstep run must reproduce.
int RunSimulate(const std::string& scenario, const std::string& out, double rate_hz,
                double duration_s);

}  // namespace dofc::nodes
