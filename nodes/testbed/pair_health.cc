#include "testbed/pair_health.hpp"

#include <algorithm>

namespace dofc::nodes {

PairHealth::PairHealth(std::vector<int> stations) : stations_(std::move(stations)) {}

PairHealth::Event PairHealth::Observe(int station, bool valid_data, dofc_wire_NodeState state,
                                      dds_instance_state_t instance_state) {
  if (std::find(stations_.begin(), stations_.end(), station) == stations_.end()) {
    return Event::kNone;
  }
  if (!valid_data) {
    if (instance_state == DDS_IST_ALIVE || finished_.count(station) || down_.count(station)) {
      return Event::kNone;
    }
    down_.insert(station);
    return Event::kLost;
  }
  switch (state) {
    case dofc_wire_NODE_DONE:
      finished_.insert(station);
      return Event::kNone;
    case dofc_wire_NODE_FAILED:
      finished_.erase(station);
      return down_.insert(station).second ? Event::kFailed : Event::kNone;
    case dofc_wire_NODE_READY:
    case dofc_wire_NODE_RUNNING:
      finished_.erase(station);
      return down_.erase(station) > 0 ? Event::kBack : Event::kNone;
    default:
      return Event::kNone;
  }
}

std::vector<int> PairHealth::Live() const {
  std::vector<int> live;
  for (int s : stations_) {
    if (!down_.count(s)) live.push_back(s);
  }
  return live;
}

}  // namespace dofc::nodes
