#include "testbed/crash_schedule.hpp"

#include <fmt/format.h>
#include <signal.h>

#include <cmath>
#include <iostream>

#include "testbed/node_common.hpp"

namespace dofc::nodes {

CrashSchedule::CrashSchedule(std::vector<scenario::CrashSpec> crashes, double rate_hz)
    : rate_hz_(rate_hz) {
  for (auto& c : crashes) crashes_.push_back({std::move(c)});
}

void CrashSchedule::Advance(int64_t step, ProcessGroup& group,
                            const std::function<void(const std::string&)>& respawn) {
  for (Pending& p : crashes_) {
    const auto at = static_cast<int64_t>(std::llround(p.spec.at_s * rate_hz_));
    if (!p.killed && step >= at) {
      p.killed = true;
      const bool sent = group.Kill(p.spec.node, SIGKILL);
      events_.push_back({{"event", "crash"},
                         {"node", p.spec.node},
                         {"scheduled_step", at},
                         {"step", step},
                         {"wall_time_ns", NowRealtimeNs()},
                         {"sent", sent}});
      std::cerr << fmt::format("dofc testbed: fault: SIGKILL {} at step {}{}\n", p.spec.node,
                               step, sent ? "" : " (it was not running)");
    }
    if (p.killed && !p.restarted && p.spec.restart_s) {
      const auto again = static_cast<int64_t>(std::llround(*p.spec.restart_s * rate_hz_));
      if (step >= again) {
        p.restarted = true;
        group.Poll();
        respawn(p.spec.node);
        events_.push_back({{"event", "restart"},
                           {"node", p.spec.node},
                           {"scheduled_step", again},
                           {"step", step},
                           {"wall_time_ns", NowRealtimeNs()}});
        std::cerr << fmt::format("dofc testbed: fault: restarted {} at step {}\n", p.spec.node,
                                 step);
      }
    }
  }
}

}  // namespace dofc::nodes
