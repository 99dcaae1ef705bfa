#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "scenario/network_loader.hpp"
#include "testbed/netns_hosts.hpp"

namespace dofc::nodes {

/// The scenario's physical link cuts (`network.link_cut`), executed by the launcher on the
/// netns hosts as the plant reports its step: the node's veth goes down at start_s and up at
/// end_s (run time, step / rate; exact to the plant's status period, about 10 ms of run time).
class LinkCutSchedule {
 public:
  LinkCutSchedule(std::vector<scenario::LinkCutSpec> cuts, double rate_hz);
  bool empty() const { return cuts_.empty(); }

  /// Cuts and restores what is due at plant step `step`. Never throws: a failing `ip` call is
  /// recorded in the event ("ok": false, "error").
  void Advance(int64_t step, NetnsHosts& hosts);

  /// [{"event": "link_down"|"link_up", "node", "scheduled_step", "step", "wall_time_ns", "ok"}].
  const nlohmann::json& events() const { return events_; }

 private:
  struct Pending {
    scenario::LinkCutSpec spec;
    bool down = false, up = false;
  };
  std::vector<Pending> cuts_;
  double rate_hz_;
  nlohmann::json events_ = nlohmann::json::array();
};

}  // namespace dofc::nodes
