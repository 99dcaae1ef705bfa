#pragma once

#include <cstdint>

namespace dofc::transport {

/// CLOCK_REALTIME in ns since the Unix epoch: the `source_time_ns` stamped into every wire
/// sample, comparable across processes on one host (and across hosts as far as NTP/PTP keeps
/// them in step). May jump if the system clock is set. Never throws.
int64_t NowRealtimeNs() noexcept;

/// CLOCK_MONOTONIC in ns since an unspecified start (boot): for periods, deadlines and local
/// latency; never jumps, not comparable across hosts. Never throws.
int64_t NowMonotonicNs() noexcept;

}  // namespace dofc::transport
