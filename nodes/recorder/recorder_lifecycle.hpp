#pragma once

#include <chrono>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace dofc::recorder {

/// When the recorder says READY and when it stops, from what it sees: READY once every
/// topic's reader matched the writers a run of its pairs has (or at the ready timeout); the
/// end once the plant reported DONE or FAILED and then every node finished with the data quiet
/// for 200 ms, or the drain time passed. Plain logic on the times it is given, no DDS; never
/// throws except std::bad_alloc.
class RecorderLifecycle {
 public:
  using Clock = std::chrono::steady_clock;

  /// @param pairs the pairs of the run; < 0: unknown (READY at once, the end not waiting for
  ///   the other nodes).
  /// @param ready_deadline READY at the latest then, matched or not.
  /// @param drain_s after the plant's DONE or FAILED, record this long at most [s].
  RecorderLifecycle(int pairs, Clock::time_point ready_deadline, double drain_s);

  /// The writers a reader of `topic` waits for before READY in a run of `pairs` pairs: one
  /// per pair on dofc/measurement and dofc/command, the pairs, the plant and the coordinator
  /// on dofc/status, one (the plant, the coordinator) on the other topics.
  static uint32_t ExpectedWriters(const std::string& topic, int pairs);

  /// Before READY, at each poll: `matched[i]` is the number of writers the reader of
  /// `topics[i]` matched. Returns why the recorder is ready now ("matched", or "ready timeout:
  /// not every writer matched" after the deadline), or nullptr while it waits and once it is
  /// ready. Precondition: topics.size() == matched.size().
  const char* CheckReady(const std::vector<std::string>& topics,
                         const std::vector<uint32_t>& matched, Clock::time_point now);
  bool ready() const { return ready_; }

  /// A status sample of node `name` in state `state` (dofc_wire_NodeState) taken at `now`: a
  /// node that reported DONE or FAILED has finished; the plant's first one starts the drain.
  void ObserveStatus(const std::string& name, int state, Clock::time_point now);
  bool plant_done() const { return plant_done_; }

  /// Whether the drain is over at `now` (only once the plant is done): the drain time passed,
  /// or every node finished and no data came since `last_data` for 200 ms.
  bool Drained(Clock::time_point now, Clock::time_point last_data) const;

  /// The recording stops at its maximum duration.
  void StopForMaxDuration() { stopped_by_ = "max duration"; }
  /// What stopped it: "plant NODE_DONE", "plant NODE_FAILED", "max duration" or (until one
  /// of those) "signal".
  const std::string& stopped_by() const { return stopped_by_; }

 private:
  int pairs_;
  Clock::time_point ready_deadline_;
  double drain_s_;
  bool ready_ = false;
  bool plant_done_ = false;
  Clock::time_point drain_until_{};
  std::set<std::string> done_nodes_;
  std::string stopped_by_ = "signal";
};

}  // namespace dofc::recorder
