#pragma once

#include <sys/types.h>

#include <chrono>
#include <map>
#include <string>
#include <vector>

namespace dofc::nodes {

/// The OS processes of one testbed run, all in one process group led by the first child, so
/// a signal reaches all of them and none outlives the launcher (each child also gets
/// PR_SET_PDEATHSIG = SIGKILL).
class ProcessGroup {
 public:
  struct Child {
    std::string name;
    pid_t pid = -1;
    int exit_code = -1;  ///< Exit status, or 128 + signal; -1 while running.
    bool running() const { return exit_code < 0; }
  };

  ProcessGroup() = default;
  ~ProcessGroup();  ///< Kills (SIGKILL) and reaps whatever still runs.
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  /// Starts `argv` (argv[0] a path) with stdout and stderr appended to `log_path`; in the
  /// network namespace set for `name` with SetNetns, if any.
  /// @throws std::runtime_error naming the child if fork/exec, the namespace or the log file
  ///   fails.
  pid_t Spawn(const std::string& name, const std::vector<std::string>& argv,
              const std::string& log_path);

  /// Reaps children that exited; returns true when none is running.
  bool Poll();
  /// Waits until every child exited or `deadline`; returns true if all exited.
  bool WaitAll(std::chrono::steady_clock::time_point deadline);
  /// Sends `signal` to the whole group.
  void Signal(int signal);
  /// SIGTERM, then SIGKILL after `grace`, then reaps everything.
  void Stop(std::chrono::milliseconds grace);
  /// The same for the newest child `name` only (if it runs): SIGTERM, SIGKILL after `grace`,
  /// then reaps it (5 s at most). The others keep running.
  void Stop(const std::string& name, std::chrono::milliseconds grace);

  const std::vector<Child>& children() const { return children_; }
  /// The newest child of that name (a restarted node has several), or null.
  Child* Find(const std::string& name);
  /// Sends `signal` to the newest child `name` if it runs; returns whether it was sent.
  bool Kill(const std::string& name, int signal);
  pid_t group() const { return group_; }
  /// Children named `name` (also restarts) start in the network namespace `netns_path` (e.g.
  /// /run/netns/NAME); "" clears it.
  void SetNetns(const std::string& name, const std::string& netns_path);

 private:
  std::map<std::string, std::string> netns_;
  std::vector<Child> children_;
  pid_t group_ = -1;
};

}  // namespace dofc::nodes
