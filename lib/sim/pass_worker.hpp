#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

namespace dofc::sim {

/// A helper thread that runs one fixed task each time it is woken, e.g. "take chunks of the
/// open NewmarkPlant pass while any are left". It sleeps (a futex wait, no CPU) between runs.
/// Every Wake is followed by a run that starts after it; wakes that arrive while a run is under
/// way are merged into one more run. The caller never waits for the thread: whatever the task
/// does must be synchronised by the task's own data (NewmarkPlant counts finished chunks).
///
/// Not copyable or movable (the thread refers to the object).
class PassWorker {
 public:
  /// Task signature: `task(context)`; it must not throw (an exception there ends the process,
  /// as from any thread function).
  using Task = void (*)(void* context);

  /// Starts the thread, asleep until the first Wake. `context` must outlive the worker.
  /// @throws std::system_error when the thread cannot be created.
  PassWorker(Task task, void* context);
  /// Stops and joins the thread (after a run under way returns).
  ~PassWorker();
  PassWorker(const PassWorker&) = delete;
  PassWorker& operator=(const PassWorker&) = delete;

  /// Has the thread run the task (again) after this call. Never blocks, does not allocate (a
  /// futex wake when the thread sleeps).
  void Wake();
  /// Runs of the task so far (for tests and benchmarks).
  uint64_t runs() const { return runs_.load(std::memory_order_acquire); }

 private:
  void Loop();

  Task task_;
  void* context_;
  std::atomic<uint32_t> wakes_{0};  // incremented by Wake; the thread runs until it has seen all
  std::atomic<uint64_t> runs_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace dofc::sim
