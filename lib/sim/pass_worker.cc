#include "sim/pass_worker.hpp"

#include <chrono>
#include <stdexcept>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace dofc::sim {
namespace {

void CpuRelax() {
#if defined(__x86_64__)
  _mm_pause();
#endif
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

PassWorker::PassWorker(int64_t spin_ns) : spin_ns_(spin_ns) {
  if (spin_ns < 0) throw std::invalid_argument("PassWorker: spin_ns must be >= 0");
  thread_ = std::thread([this] { Loop(); });
}

PassWorker::~PassWorker() {
  Wait();
  stop_.store(true, std::memory_order_release);
  requested_.fetch_add(1, std::memory_order_release);
  requested_.notify_one();
  thread_.join();
}

void PassWorker::Start(Task task, void* context) {
  task_ = task;
  context_ = context;
  // Release: the task and its inputs are visible to the thread once it sees the new count.
  requested_.fetch_add(1, std::memory_order_release);
  requested_.notify_one();
}

void PassWorker::Wait() {
  const uint32_t want = requested_.load(std::memory_order_relaxed);
  uint32_t done = finished_.load(std::memory_order_acquire);
  if (done == want) return;
  const int64_t until = NowNs() + spin_ns_;
  for (int i = 0; done != want; ++i) {
    CpuRelax();
    done = finished_.load(std::memory_order_acquire);
    if ((i & 63) == 63 && NowNs() >= until) break;
  }
  while (done != want) {
    finished_.wait(done, std::memory_order_acquire);
    done = finished_.load(std::memory_order_acquire);
  }
}

void PassWorker::Loop() {
  uint32_t seen = 0;
  for (;;) {
    requested_.wait(seen, std::memory_order_acquire);
    const uint32_t now = requested_.load(std::memory_order_acquire);
    if (now == seen) continue;  // spurious wake-up
    seen = now;
    if (stop_.load(std::memory_order_acquire)) return;
    task_(context_);
    // Release: what the task wrote is visible to the caller once Wait sees the count.
    finished_.store(seen, std::memory_order_release);
    finished_.notify_one();
  }
}

}  // namespace dofc::sim
