#pragma once

#include <string>

namespace dofc::runtime {

/// Opt-in real-time scheduling of the loop's critical threads, and only those: Cyclone's
/// receive threads (where the nodes react, DataListener) at `priority + 1` and the plant's loop
/// thread at `priority`, SCHED_FIFO. Everything else (Cyclone's event and housekeeping
/// threads, the coordinator, the recorder, the launcher) stays SCHED_OTHER: giving every thread
/// of every process one FIFO priority starves the polling threads and deadlocks start-up on
/// two cores (measured, tests/bench/README.md).
///
/// The testbed passes the choice to its nodes as DOFC_RT_PRIORITY (1..89; unset or 0: off).
struct RealtimePriority {
  int priority = 0;  ///< 0: off.
  /// Whether this process may use SCHED_FIFO (CAP_SYS_NICE or an RLIMIT_RTPRIO above it),
  /// found by trying on a short-lived thread; false with the reason in `why` otherwise.
  bool permitted = false;
  std::string why;

  /// Reads DOFC_RT_PRIORITY and checks the permission once.
  /// @throws std::invalid_argument naming the variable if it is not an integer in [0, 89].
  static RealtimePriority FromEnvironment();

  /// The Cyclone configuration fragment that makes one receive thread ("recv", serving every
  /// socket: MultipleReceiveThreads false, as Cyclone 0.10 schedules only that name) SCHED_FIFO
  /// at priority + 1; "" when off or not permitted.
  std::string CycloneThreadsXml() const;

  /// Makes the calling thread SCHED_FIFO at `priority`. Returns false (and says why in `reason`)
  /// when off, not permitted or refused; the thread then keeps its policy. Never throws.
  bool ApplyToThisThread(std::string* reason) const noexcept;

  static constexpr int kMaxPriority = 89;
  static constexpr char kVariable[] = "DOFC_RT_PRIORITY";
};

}  // namespace dofc::runtime
