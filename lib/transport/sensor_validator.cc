#include "transport/sensor_validator.hpp"

#include <algorithm>
#include <cmath>

namespace dofc::transport {

SensorValidator::SensorValidator(uint32_t station, int64_t max_age_steps, bool lockstep,
                                 std::function<bool(dds_instance_handle_t)> still_matched)
    : station_(station),
      window_{std::max<int64_t>(0, max_age_steps), lockstep ? 1 : kRealtimeSensorLeadSteps},
      pins_(std::move(still_matched), std::max<int64_t>(0, max_age_steps)) {}

RefusalReason SensorValidator::Check(const dofc_wire_SensorSample& s,
                                     dds_instance_handle_t writer) {
  if (!std::isfinite(s.rate) || !std::isfinite(s.displacement)) return RefusalReason::kNotFinite;
  if (s.station != station_) return RefusalReason::kUnknownStation;
  if (!window_.Contains(s.step, newest_)) return RefusalReason::kStepOutOfWindow;
  if (!pins_.Admit(0, writer, std::max<int64_t>(newest_, 0))) return RefusalReason::kSecondWriter;
  newest_ = std::max(newest_, s.step);
  return RefusalReason::kAccepted;
}

}  // namespace dofc::transport
