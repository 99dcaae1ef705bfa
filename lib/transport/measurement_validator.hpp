#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dofc.h"
#include "transport/refusal_reason.hpp"
#include "transport/step_window.hpp"
#include "transport/writer_pins.hpp"

namespace dofc::transport {

/// A pair's check of every peer's dofc/measurement sample before use, in this order:
///  1. `rate` and `displacement` finite (kNotFinite);
///  2. `station` part of the gain epoch in force or of the pending one (kNotInEpoch);
///  3. `step` in [k - max_age, k + 1] of the receiver's step k, the newest plant step that
///     arrived on its own sensor link (in lockstep a peer can be at most one step ahead of it:
///     step k + 1 exists only after the plant took every command of step k; before the
///     receiver's first sample, k = -1: only step 0, so a restarted pair takes its peers' again
///     once its own sample is in), and `sample_step` in [-1, step] (kStepOutOfWindow);
///  4. the writer is the one pinned for the station, re-pinned after it is unmatched or silent
///     for more than max_age steps (a restarted pair; WriterPins; kSecondWriter).
/// Never throws except std::bad_alloc on a station's first pin or SetEpochStations.
class MeasurementValidator {
 public:
  /// @param max_age_steps the window behind the receiver's step, >= 0.
  MeasurementValidator(int64_t max_age_steps,
                       std::function<bool(dds_instance_handle_t)> still_matched = {});

  /// The stations of the epoch in force and of the pending one (may repeat).
  void SetEpochStations(std::vector<uint32_t> current, const std::vector<uint32_t>& pending);

  /// The verdict on `m` from `writer` at the receiver's step `k` (-1: none yet).
  RefusalReason Check(const dofc_wire_Measurement& m, dds_instance_handle_t writer, int64_t k);

  const StepWindow& window() const { return window_; }

 private:
  std::vector<uint32_t> stations_;
  StepWindow window_;
  WriterPins<uint32_t> pins_;
};

}  // namespace dofc::transport
