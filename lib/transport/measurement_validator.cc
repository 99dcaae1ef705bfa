#include "transport/measurement_validator.hpp"

#include <algorithm>
#include <cmath>

namespace dofc::transport {

MeasurementValidator::MeasurementValidator(int64_t max_age_steps,
                                           std::function<bool(dds_instance_handle_t)> still_matched)
    : window_{std::max<int64_t>(0, max_age_steps), 1},
      pins_(std::move(still_matched), std::max<int64_t>(0, max_age_steps)) {}

void MeasurementValidator::SetEpochStations(std::vector<uint32_t> current,
                                            const std::vector<uint32_t>& pending) {
  stations_ = std::move(current);
  stations_.insert(stations_.end(), pending.begin(), pending.end());
}

RefusalReason MeasurementValidator::Check(const dofc_wire_Measurement& m,
                                          dds_instance_handle_t writer, int64_t k) {
  if (!std::isfinite(m.rate) || !std::isfinite(m.displacement)) return RefusalReason::kNotFinite;
  if (std::find(stations_.begin(), stations_.end(), m.station) == stations_.end()) {
    return RefusalReason::kNotInEpoch;
  }
  // Before the receiver's own first sample (k < 0) the window is that of k = -1: only step 0
  // (StepWindow alone would accept any step there, and the first writer would be pinned).
  const bool in_window =
      k < 0 ? m.step >= 0 && m.step <= window_.ahead - 1 : window_.Contains(m.step, k);
  if (!in_window || m.sample_step < -1 || m.sample_step > m.step) {
    return RefusalReason::kStepOutOfWindow;
  }
  if (!pins_.Admit(m.station, writer, k)) return RefusalReason::kSecondWriter;
  return RefusalReason::kAccepted;
}

}  // namespace dofc::transport
