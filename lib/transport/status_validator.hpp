#pragma once

#include <cstring>
#include <functional>
#include <string>

#include "dofc.h"
#include "transport/refusal_reason.hpp"
#include "transport/writer_pins.hpp"

namespace dofc::transport {

/// Every node's check of a dofc/status sample before it acts on it, in this order:
///  1. `name` non-empty and terminated within its bound, `state` a NodeState (kInvalidValue);
///  2. `progress`: latency_p50_us, latency_p99_us and energy finite (kNotFinite) and >= 0,
///     steps >= 0 (kInvalidValue); the counts are unsigned on the wire;
///  3. the writer is the one pinned for the name: the first writer a name's status came from,
///     re-pinned only after it is gone: unmatched, or its own writer's instance not alive any
///     more (NotAlive: liveliness lost within about one status lease after a crash) — a
///     restarted node (WriterPins; kSecondWriter). With DDS Security the permissions bind the
///     name's writer to its identity as well.
/// Samples without data (liveliness lost, disposed) carry only the key and are not checked.
/// Never throws except std::bad_alloc on a name's first pin.
class StatusValidator {
 public:
  explicit StatusValidator(std::function<bool(dds_instance_handle_t)> still_matched = {})
      : pins_(std::move(still_matched)) {}

  /// A sample without data of the name's instance, not alive any more (disposed, or without
  /// live writers: Cyclone disposes a writer's instances when its liveliness is lost), from
  /// `writer`: if that is the pinned writer, the pin is released and the name's next writer is
  /// pinned (a restarted node). Another writer's dispose releases nothing.
  void NotAlive(const dofc_wire_NodeStatus& s, dds_instance_handle_t writer) {
    const std::string name(s.name, strnlen(s.name, sizeof s.name));
    if (pins_.Pinned(name) == writer) pins_.Release(name);
  }

  /// The verdict on `s` from `writer`.
  RefusalReason Check(const dofc_wire_NodeStatus& s, dds_instance_handle_t writer);

 private:
  WriterPins<std::string> pins_;
};

}  // namespace dofc::transport
