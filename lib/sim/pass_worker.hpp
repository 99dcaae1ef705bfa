#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

namespace dofc::sim {

/// One helper thread that runs a task on request while its caller does a share of the same
/// work, e.g. half of the chunks of a NewmarkPlant pass. Start hands it the task; Wait returns
/// once the task has returned. The thread sleeps (a futex wait, no CPU) between tasks; Wait
/// spins for up to `spin_ns` before it sleeps too, since the task usually ends about when the
/// caller's share does and a sleeping caller wakes tens of microseconds late on a VM.
///
/// Not copyable or movable (the thread refers to the object). One caller thread at a time.
class PassWorker {
 public:
  /// Task signature: `task(context)`; it must not throw (an exception there ends the process,
  /// as from any thread function).
  using Task = void (*)(void* context);

  /// Starts the thread. @param spin_ns how long Wait spins before sleeping [ns], >= 0.
  /// @throws std::system_error when the thread cannot be created.
  explicit PassWorker(int64_t spin_ns = 50'000);
  /// Stops and joins the thread (after a running task returns).
  ~PassWorker();
  PassWorker(const PassWorker&) = delete;
  PassWorker& operator=(const PassWorker&) = delete;

  /// Runs task(context) on the helper thread. Precondition: the last Start was waited for.
  /// Never blocks, does not allocate.
  void Start(Task task, void* context);
  /// Returns once the task of the last Start has returned (at once when there is none).
  /// Everything the task wrote is visible to the caller afterwards.
  void Wait();

 private:
  void Loop();

  Task task_ = nullptr;
  void* context_ = nullptr;
  int64_t spin_ns_ = 0;
  // Tasks requested and finished; Start increments requested_, the thread finished_.
  std::atomic<uint32_t> requested_{0};
  std::atomic<uint32_t> finished_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace dofc::sim
