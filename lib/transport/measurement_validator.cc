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
  if (!window_.Contains(m.step, k) || m.sample_step < -1 || m.sample_step > m.step) {
    return RefusalReason::kStepOutOfWindow;
  }
  if (!pins_.Admit(m.station, writer, k)) return RefusalReason::kSecondWriter;
  return RefusalReason::kAccepted;
}

}  // namespace dofc::transport
