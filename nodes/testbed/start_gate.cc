#include "testbed/start_gate.hpp"

#include <utility>

namespace dofc::nodes {

StartGate::StartGate(std::set<std::string> expected) : expected_(std::move(expected)) {}

bool StartGate::Observe(const std::string& name, dofc_wire_NodeState state,
                        const std::string& detail) {
  if (!expected_.count(name)) return false;
  last_detail_[name] = detail;
  if (state == dofc_wire_NODE_READY) ready_.insert(name);
  return state == dofc_wire_NODE_FAILED;
}

std::string StartGate::Missing() const {
  std::string missing;
  for (const auto& e : expected_) {
    if (ready_.count(e)) continue;
    const auto said = last_detail_.find(e);
    missing += " " + e +
               (said == last_detail_.end() ? std::string(" (no status seen)")
                                           : " (last said: \"" + said->second + "\")");
  }
  return missing;
}

}  // namespace dofc::nodes
