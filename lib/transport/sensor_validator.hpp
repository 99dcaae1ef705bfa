#pragma once

#include <cstdint>
#include <functional>

#include "dofc.h"
#include "transport/refusal_reason.hpp"
#include "transport/step_window.hpp"
#include "transport/writer_pins.hpp"

namespace dofc::transport {

/// A pair's check of every dofc/sensor sample of its own station before use, in this order:
///  1. `rate` and `displacement` finite (kNotFinite);
///  2. `station` the pair's own (kUnknownStation; the reader filters other stations first);
///  3. `step` in [p - max_age, p + ahead] of p, the newest step accepted so far (any step >= 0
///     for the first sample, so a restarted pair joins a running plant): ahead is 1 in lockstep
///     (the plant publishes step p + 1 only after every command of step p) and
///     kRealtimeSensorLeadSteps in realtime, where the plant runs on the wall clock and a stalled
///     pair legitimately sees the steps jump (kStepOutOfWindow);
///  4. the writer is the plant's: the first sensor writer seen, re-pinned only after it is gone
///     (WriterPins; kSecondWriter).
/// Never throws except std::bad_alloc on the first pin.
class SensorValidator {
 public:
  /// Realtime: how far ahead of the newest accepted step a sample may be [steps] (2^20: about
  /// 17 min at 1 kHz; only a wrapped or forged step is further).
  static constexpr int64_t kRealtimeSensorLeadSteps = int64_t{1} << 20;

  SensorValidator(uint32_t station, int64_t max_age_steps, bool lockstep,
                  std::function<bool(dds_instance_handle_t)> still_matched = {});

  /// The verdict on `s` from `writer`; an accepted sample advances the reference step.
  RefusalReason Check(const dofc_wire_SensorSample& s, dds_instance_handle_t writer);

  const StepWindow& window() const { return window_; }

 private:
  uint32_t station_;
  StepWindow window_;
  int64_t newest_ = -1;
  WriterPins<int> pins_;
};

}  // namespace dofc::transport
