#include "transport/command_validator.hpp"

#include <algorithm>
#include <cmath>

namespace dofc::transport {

CommandValidator::CommandValidator(std::vector<uint32_t> stations, double max_force_n,
                                   int64_t max_age_steps,
                                   std::function<bool(dds_instance_handle_t)> still_matched)
    : stations_(std::move(stations)),
      max_force_n_(max_force_n),
      window_{std::max<int64_t>(0, max_age_steps), 0},
      pins_(std::move(still_matched), std::max<int64_t>(0, max_age_steps)) {}

RefusalReason CommandValidator::Check(const dofc_wire_Command& c, dds_instance_handle_t writer,
                                      int64_t k) {
  if (!std::isfinite(c.force)) return RefusalReason::kNotFinite;
  if (std::find(stations_.begin(), stations_.end(), c.station) == stations_.end()) {
    return RefusalReason::kUnknownStation;
  }
  if (!(std::abs(c.force) <= max_force_n_)) return RefusalReason::kForceOutOfRange;
  // Before the plant's step 0 (k < 0) it has published no sample, so no command answers one:
  // refused, and it pins no writer (StepWindow alone would accept any step there).
  if (k < 0 || !window_.Contains(c.step, k) || c.sample_step < -1 || c.sample_step > c.step) {
    return RefusalReason::kStepOutOfWindow;
  }
  if (!pins_.Admit(c.station, writer, k)) return RefusalReason::kSecondWriter;
  return RefusalReason::kAccepted;
}

}  // namespace dofc::transport
