#pragma once

#include <map>
#include <set>
#include <string>

#include "dofc.h"

namespace dofc::nodes {

/// The plant's start gate: which of the nodes it waits for (every pair, the coordinator and,
/// when the run has one, the recorder) have said READY, and what the others last said, from
/// their status samples. Plain logic, no DDS; never throws except std::bad_alloc.
class StartGate {
 public:
  /// @param expected the node names to wait for (transport::node_names.hpp).
  explicit StartGate(std::set<std::string> expected);

  /// One valid status sample of node `name`: READY counts it in, FAILED makes the gate fail;
  /// every state's `detail` is kept as what the node last said. Samples of nodes not expected
  /// are ignored. Returns true if `name` is expected and reported FAILED.
  bool Observe(const std::string& name, dofc_wire_NodeState state, const std::string& detail);

  /// Whether every expected node has said READY.
  bool open() const { return ready_.size() >= expected_.size(); }

  /// The nodes not ready yet, in name order, each with what it last said, for the start
  /// timeout's message: ` sa-9 (no status seen) coordinator (last said: "…")`, one leading
  /// space per node; empty once open().
  std::string Missing() const;

 private:
  std::set<std::string> expected_;
  std::set<std::string> ready_;
  std::map<std::string, std::string> last_detail_;
};

}  // namespace dofc::nodes
