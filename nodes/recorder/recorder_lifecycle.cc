#include "recorder/recorder_lifecycle.hpp"

#include "dofc.h"
#include "transport/node_names.hpp"
#include "transport/topic_names.hpp"

namespace dofc::recorder {

RecorderLifecycle::RecorderLifecycle(int pairs, Clock::time_point ready_deadline, double drain_s)
    : pairs_(pairs), ready_deadline_(ready_deadline), drain_s_(drain_s) {}

uint32_t RecorderLifecycle::ExpectedWriters(const std::string& topic, int pairs) {
  const auto n = static_cast<uint32_t>(pairs);
  if (topic == transport::kMeasurementTopic || topic == transport::kCommandTopic) return n;
  if (topic == transport::kStatusTopic) return n + 2;  // plant, coordinator, the pairs
  return 1;                                            // sensor, gain, plant_state
}

const char* RecorderLifecycle::CheckReady(const std::vector<std::string>& topics,
                                          const std::vector<uint32_t>& matched,
                                          Clock::time_point now) {
  if (ready_) return nullptr;
  bool all = true;
  for (size_t i = 0; i < topics.size() && pairs_ >= 0; ++i) {
    if (matched[i] < ExpectedWriters(topics[i], pairs_)) all = false;
  }
  if (!all && now <= ready_deadline_) return nullptr;
  ready_ = true;
  return all ? "matched" : "ready timeout: not every writer matched";
}

void RecorderLifecycle::ObserveStatus(const std::string& name, int state, Clock::time_point now) {
  const bool finished = state == dofc_wire_NODE_DONE || state == dofc_wire_NODE_FAILED;
  if (!finished) return;
  done_nodes_.insert(name);
  if (name != transport::kPlantNode || plant_done_) return;
  plant_done_ = true;
  stopped_by_ = state == dofc_wire_NODE_DONE ? "plant NODE_DONE" : "plant NODE_FAILED";
  drain_until_ =
      now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(drain_s_));
}

bool RecorderLifecycle::Drained(Clock::time_point now, Clock::time_point last_data) const {
  if (!plant_done_) return false;
  // Until every node said DONE (their final statuses belong in the file) and the data has been
  // quiet for 200 ms, at most drain_s.
  const bool all_done = pairs_ < 0 || done_nodes_.size() >= static_cast<size_t>(pairs_) + 2;
  return now >= drain_until_ || (all_done && now - last_data > std::chrono::milliseconds(200));
}

}  // namespace dofc::recorder
