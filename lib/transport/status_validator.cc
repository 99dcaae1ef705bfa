#include "transport/status_validator.hpp"

#include <cmath>
#include <cstring>

namespace dofc::transport {

RefusalReason StatusValidator::Check(const dofc_wire_NodeStatus& s, dds_instance_handle_t writer) {
  const size_t len = strnlen(s.name, sizeof s.name);
  if (len == 0 || len == sizeof s.name) return RefusalReason::kInvalidValue;
  if (s.state < dofc_wire_NODE_STARTING || s.state > dofc_wire_NODE_FAILED) {
    return RefusalReason::kInvalidValue;
  }
  const dofc_wire_NodeProgress& p = s.progress;
  for (const double v : {p.latency_p50_us, p.latency_p99_us, p.energy}) {
    if (!std::isfinite(v)) return RefusalReason::kNotFinite;
    if (v < 0.0) return RefusalReason::kInvalidValue;
  }
  if (p.steps < 0) return RefusalReason::kInvalidValue;
  if (!pins_.Admit(std::string(s.name, len), writer)) return RefusalReason::kSecondWriter;
  return RefusalReason::kAccepted;
}

}  // namespace dofc::transport
