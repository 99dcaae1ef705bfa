#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dofc.h"
#include "transport/refusal_reason.hpp"
#include "transport/step_window.hpp"
#include "transport/writer_pins.hpp"

namespace dofc::transport {

/// The plant's check of every dofc/command sample before use, in this order (the first rule
/// broken is the reason):
///  1. `force` finite (kNotFinite);
///  2. `station` one of the run's pairs (kUnknownStation);
///  3. |force| <= max_force_n (kForceOutOfRange): commands beyond the limit are *refused*, not
///     saturated (a command that large is not a controller's; the actuator's own saturation,
///     design.actuator.saturation, still clips accepted ones and is counted as `saturated`);
///  4. `step` in [k - max_age, k] of the plant's step k (a pair answers a sample the plant has
///     published, never a later one; before step 0, k < 0, there is none, so every command is
///     refused) and `sample_step` in [-1, step] (kStepOutOfWindow);
///  5. the writer is the one pinned for the station: the first writer a station's commands came
///     from, re-pinned only after it is gone: unmatched, or silent for more than max_age plant
///     steps (a restarted pair; WriterPins; kSecondWriter).
/// Never throws except std::bad_alloc on a station's first pin.
class CommandValidator {
 public:
  /// @param stations the run's pairs (1-based DOF indices).
  /// @param max_force_n the command limit [N], > 0.
  /// @param max_age_steps the window behind the plant's step, >= 0.
  /// @param still_matched see WriterPins.
  CommandValidator(std::vector<uint32_t> stations, double max_force_n, int64_t max_age_steps,
                   std::function<bool(dds_instance_handle_t)> still_matched = {});

  /// The verdict on `c` from `writer` at the plant's step `k` (-1 before step 0).
  RefusalReason Check(const dofc_wire_Command& c, dds_instance_handle_t writer, int64_t k);

  double max_force_n() const { return max_force_n_; }
  const StepWindow& window() const { return window_; }

 private:
  std::vector<uint32_t> stations_;
  double max_force_n_;
  StepWindow window_;
  WriterPins<uint32_t> pins_;
};

}  // namespace dofc::transport
