#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "scenario/network_loader.hpp"
#include "testbed/process_group.hpp"

namespace dofc::nodes {

/// The scenario's node crashes (SIGKILL at run time at_s, restart at restart_s), executed by
/// the launcher as the plant reports its step. Times are run time (step / rate) in both clock
/// modes; the kill happens at the first plant status at or after that step, so its step is
/// exact to the plant's status period (about 10 ms of run time), not to the step.
class CrashSchedule {
 public:
  CrashSchedule(std::vector<scenario::CrashSpec> crashes, double rate_hz);
  bool empty() const { return crashes_.empty(); }

  /// Kills and restarts what is due at plant step `step`. `respawn(name)` starts the node
  /// again with its original arguments. Never throws for a node that already exited (the
  /// event records it).
  void Advance(int64_t step, ProcessGroup& group,
               const std::function<void(const std::string&)>& respawn);

  /// [{"event": "crash"|"restart", "node", "scheduled_step", "step", "wall_time_ns"}].
  const nlohmann::json& events() const { return events_; }

 private:
  struct Pending {
    scenario::CrashSpec spec;
    bool killed = false, restarted = false;
  };
  std::vector<Pending> crashes_;
  double rate_hz_;
  nlohmann::json events_ = nlohmann::json::array();
};

}  // namespace dofc::nodes
