#pragma once

#include <atomic>
#include <chrono>
#include <string>

#include <dds/dds.h>

#include "transport/participant.hpp"

namespace dofc::transport {

/// Blocks a node's cycle until data arrives on any attached reader, the guard is triggered from
/// another thread, or a signal handler called NotifyFromSignal(). Owns a Cyclone waitset and a
/// guard condition; each attached reader gets a read condition on any sample state (owned by
/// the reader, so destroying the reader detaches it). Must not outlive the Participant.
/// Non-copyable, non-movable (the signal flag's address is handed to signal handlers).
class WaitSet {
 public:
  /// @throws TransportError if dds_create_waitset / dds_create_guardcondition /
  ///   dds_waitset_attach fails.
  explicit WaitSet(Participant& participant);
  ~WaitSet();
  WaitSet(const WaitSet&) = delete;
  WaitSet& operator=(const WaitSet&) = delete;

  /// Wakes Wait() whenever `reader` (a Reader<T>::handle()) holds any sample. Wait() keeps
  /// returning true until the samples are taken.
  /// @throws TransportError if dds_create_readcondition / dds_waitset_attach fails.
  void AttachReader(dds_entity_t reader, const std::string& topic_name);
  template <class R>
  void Attach(const R& reader) {
    AttachReader(reader.handle(), reader.topic_name());
  }

  /// Waits at most `timeout` (negative: 0; above kMaxTimeout: kMaxTimeout). Returns true if woken by data, Trigger() or
  /// NotifyFromSignal() (see guard_fired() / signal_fired()), false on timeout or on a Cyclone
  /// error (then last_error() != DDS_RETCODE_OK). Never throws. The guard and signal flags are
  /// reset by the Wait that reports them.
  bool Wait(std::chrono::nanoseconds timeout) noexcept;

  /// Wakes a concurrent or the next Wait(). Thread-safe; NOT async-signal-safe (Cyclone takes a
  /// mutex): from a signal handler use NotifyFromSignal(). Never throws; a Cyclone error is
  /// recorded in last_error().
  void Trigger() noexcept;
  /// Async-signal-safe wake-up: sets a lock-free flag that Wait() polls at least every
  /// kSignalPoll, so the wake-up latency is at most that.
  void NotifyFromSignal() noexcept { signal_.store(true, std::memory_order_relaxed); }

  /// Whether the last Wait() returning true was (also) woken by Trigger().
  bool guard_fired() const { return guard_fired_; }
  /// Whether the last Wait() returning true was (also) woken by NotifyFromSignal().
  bool signal_fired() const { return signal_fired_; }
  dds_return_t last_error() const { return last_error_; }
  dds_entity_t handle() const { return waitset_; }

  /// Longest slice of one dds_waitset_wait, i.e. the worst-case latency of NotifyFromSignal().
  static constexpr std::chrono::milliseconds kSignalPoll{10};
  /// Longest wait of one Wait() call (about 11.6 days).
  static constexpr std::chrono::nanoseconds kMaxTimeout{1'000'000'000'000'000};

 private:
  static_assert(std::atomic<bool>::is_always_lock_free);
  dds_entity_t waitset_ = 0;
  dds_entity_t guard_ = 0;
  std::atomic<bool> signal_{false};
  bool guard_fired_ = false;
  bool signal_fired_ = false;
  dds_return_t last_error_ = DDS_RETCODE_OK;
};

}  // namespace dofc::transport
