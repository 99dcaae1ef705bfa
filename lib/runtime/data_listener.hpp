#pragma once

#include <dds/dds.h>

#include <functional>
#include <string>

namespace dofc::runtime {

/// Runs `on_data` in Cyclone's receive thread whenever `reader` gets data (a DDS
/// on_data_available listener): the node reacts where the data arrives, without waking another
/// thread through a waitset (one thread hand-off less per hop). `on_data` must not throw and
/// must not block for long; it runs concurrently with the node's own thread, so both take the
/// node's lock. Cyclone delivers a node's write to its own readers of the same topic from
/// inside the write, in the writing thread: a node that writes such a topic while holding its
/// lock must make `on_data` skip that re-entry (sa_node.cc: a thread-local flag), or ignore
/// local samples (QoS ignorelocal).
/// Non-copyable, non-movable; destruction removes the listener and waits for a running
/// callback to return.
class DataListener {
 public:
  /// @throws std::runtime_error naming dds_create_listener / dds_set_listener and the topic.
  DataListener(dds_entity_t reader, const std::string& topic_name, std::function<void()> on_data);
  ~DataListener();
  DataListener(const DataListener&) = delete;
  DataListener& operator=(const DataListener&) = delete;

  /// How the testbed nodes react to cycle data: kListener (default: the cycle runs in Cyclone's
  /// receive thread, one pass per sample, no thread hand-off) or kWaitSet (the node's own
  /// thread woken by a waitset, one pass per wake-up over everything that arrived). Measured
  /// interleaved on the 2-core VM (tests/bench/README.md, issue 15, 2026-12-23), the listener
  /// misses fewer deadlines at n = 2, 4 and 8 pairs quiet and loaded, and it is the only one
  /// that --rt-priority helps (the cycle then runs in the SCHED_FIFO receive thread): n = 2 at
  /// 1 kHz under two busy loops 0.56 % against 12.8 % (waitset) and 21 % (listener, no
  /// priority). From the environment variable DOFC_REACTION ("listener" | "waitset"), which
  /// `dofc testbed run --reaction` sets for its nodes.
  /// @throws std::invalid_argument naming the variable and its value if it is anything else.
  enum class Reaction { kListener, kWaitSet };
  static Reaction FromEnvironment();
  static constexpr char kVariable[] = "DOFC_REACTION";
  static const char* Name(Reaction r) { return r == Reaction::kListener ? "listener" : "waitset"; }

 private:
  static void Trampoline(dds_entity_t reader, void* arg);
  dds_entity_t reader_;
  std::function<void()> on_data_;
  dds_listener_t* listener_ = nullptr;
};

}  // namespace dofc::runtime
