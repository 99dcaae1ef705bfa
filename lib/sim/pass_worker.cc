#include "sim/pass_worker.hpp"

namespace dofc::sim {

PassWorker::PassWorker(Task task, void* context) : task_(task), context_(context) {
  thread_ = std::thread([this] { Loop(); });
}

PassWorker::~PassWorker() {
  stop_.store(true, std::memory_order_release);
  wakes_.fetch_add(1, std::memory_order_release);
  wakes_.notify_one();
  thread_.join();
}

void PassWorker::Wake() {
  wakes_.fetch_add(1, std::memory_order_release);
  wakes_.notify_one();
}

void PassWorker::Loop() {
  uint32_t seen = 0;
  for (;;) {
    wakes_.wait(seen, std::memory_order_acquire);
    seen = wakes_.load(std::memory_order_acquire);
    if (stop_.load(std::memory_order_acquire)) return;
    // Wakes after this load make `seen` stale, so the next wait returns at once: one more run.
    task_(context_);
    runs_.fetch_add(1, std::memory_order_release);
  }
}

}  // namespace dofc::sim
