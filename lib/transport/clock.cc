#include "transport/clock.hpp"

#include <time.h>

namespace dofc::transport {
namespace {

int64_t Now(clockid_t clock) noexcept {
  timespec ts{};
  // clock_gettime cannot fail for these clocks on Linux (valid id, valid pointer).
  (void)clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + static_cast<int64_t>(ts.tv_nsec);
}

}  // namespace

int64_t NowRealtimeNs() noexcept { return Now(CLOCK_REALTIME); }
int64_t NowMonotonicNs() noexcept { return Now(CLOCK_MONOTONIC); }

}  // namespace dofc::transport
