#pragma once

#include <dds/dds.h>

#include <set>
#include <vector>

#include "dofc.h"

namespace dofc::nodes {

/// Which pairs are down, from their status samples: the coordinator's failover input. A pair is
/// down once it reports FAILED or its status instance stops being alive (its process died: an
/// invalid sample, not alive) without having reported DONE first; it is back at its next READY
/// or RUNNING. A pair that reported DONE has finished the run, so its process exiting is not a
/// failure (before this rule, a pair's exit overtaking the plant's DONE made the coordinator
/// publish a failover epoch after the run had ended). Plain logic, no DDS; never throws except
/// std::bad_alloc.
class PairHealth {
 public:
  enum class Event { kNone, kLost, kFailed, kBack };

  /// @param stations every pair of the run (1-based); samples of other stations are ignored.
  explicit PairHealth(std::vector<int> stations);

  /// One status sample of `station`'s pair: `valid_data` with its `state`, or an invalid sample
  /// (dispose / no writers) with the instance's `instance_state`. Returns what changed.
  Event Observe(int station, bool valid_data, dofc_wire_NodeState state,
                dds_instance_state_t instance_state);

  const std::set<int>& down() const { return down_; }
  /// The pairs not down, in the order of the constructor's `stations`.
  std::vector<int> Live() const;

 private:
  std::vector<int> stations_;
  std::set<int> down_;
  std::set<int> finished_;  // reported DONE (and not READY or RUNNING since)
};

}  // namespace dofc::nodes
