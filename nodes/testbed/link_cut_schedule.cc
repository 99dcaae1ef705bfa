#include "testbed/link_cut_schedule.hpp"

#include <fmt/format.h>

#include <cmath>
#include <iostream>

#include "testbed/node_common.hpp"

namespace dofc::nodes {

LinkCutSchedule::LinkCutSchedule(std::vector<scenario::LinkCutSpec> cuts, double rate_hz)
    : rate_hz_(rate_hz) {
  for (auto& c : cuts) cuts_.push_back({std::move(c)});
}

void LinkCutSchedule::Advance(int64_t step, NetnsHosts& hosts) {
  auto act = [&](Pending& p, bool up, double at_s) {
    const auto at = static_cast<int64_t>(std::llround(at_s * rate_hz_));
    if (step < at) return false;
    std::string error;
    const bool ok = hosts.SetLink(p.spec.node, up, &error);
    nlohmann::json e = {{"event", up ? "link_up" : "link_down"},
                        {"node", p.spec.node},
                        {"scheduled_step", at},
                        {"step", step},
                        {"wall_time_ns", NowRealtimeNs()},
                        {"ok", ok}};
    if (!ok) e["error"] = error;
    events_.push_back(e);
    std::cerr << fmt::format("dofc testbed: fault: link of {} {} at step {}{}\n", p.spec.node,
                             up ? "restored" : "cut", step, ok ? "" : " FAILED: " + error);
    return true;
  };
  for (Pending& p : cuts_) {
    if (!p.down) p.down = act(p, false, p.spec.start_s);
    if (p.down && !p.up) p.up = act(p, true, p.spec.end_s);
  }
}

}  // namespace dofc::nodes
