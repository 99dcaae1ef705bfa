#include "runtime/realtime_priority.hpp"

#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace dofc::runtime {
namespace {

// Tries SCHED_FIFO at `priority` on a throwaway thread: 0 or the errno.
int TryFifo(int priority) {
  int err = 0;
  std::thread t([&] {
    sched_param sp{};
    sp.sched_priority = priority;
    err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  });
  t.join();
  return err;
}

}  // namespace

RealtimePriority RealtimePriority::FromEnvironment() {
  RealtimePriority r;
  const char* v = std::getenv(kVariable);
  if (v == nullptr || *v == '\0') return r;
  char* end = nullptr;
  errno = 0;
  const long p = std::strtol(v, &end, 10);
  if (errno != 0 || end == v || *end != '\0' || p < 0 || p > kMaxPriority) {
    throw std::invalid_argument(fmt::format(
        "{} is '{}', expected an integer in [0, {}] (0 or unset: no real-time priority)",
        kVariable, v, kMaxPriority));
  }
  r.priority = static_cast<int>(p);
  if (r.priority == 0) return r;
  const int err = TryFifo(r.priority + 1);
  r.permitted = err == 0;
  if (!r.permitted) {
    r.why = fmt::format("SCHED_FIFO {} refused: {} (run as root or raise RLIMIT_RTPRIO)",
                        r.priority + 1, std::strerror(err));
  }
  return r;
}

std::string RealtimePriority::CycloneThreadsXml() const {
  if (priority == 0 || !permitted) return "";
  // Cyclone 0.10 can schedule only the single receive thread "recv" by name (its per-socket
  // "recvUC"/"recvMC" threads are not configurable), so one receive thread serves every
  // socket here.
  return fmt::format(
      "<Internal><MultipleReceiveThreads>false</MultipleReceiveThreads></Internal>"
      "<Threads><Thread Name=\"recv\"><Scheduling><Class>realtime</Class>"
      "<Priority>{}</Priority></Scheduling></Thread></Threads>",
      priority + 1);
}

bool RealtimePriority::ApplyToThisThread(std::string* reason) const noexcept {
  if (priority == 0) {
    if (reason != nullptr) *reason = "off";
    return false;
  }
  if (!permitted) {
    if (reason != nullptr) *reason = why;
    return false;
  }
  sched_param sp{};
  sp.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (err != 0 && reason != nullptr) {
    *reason = fmt::format("pthread_setschedparam(SCHED_FIFO, {}): {}", priority, std::strerror(err));
  }
  return err == 0;
}

}  // namespace dofc::runtime
