#include "transport/status_validator.hpp"

#include <cstring>

namespace dofc::transport {

RefusalReason StatusValidator::Check(const dofc_wire_NodeStatus& s, dds_instance_handle_t writer) {
  const size_t len = strnlen(s.name, sizeof s.name);
  if (len == 0 || len == sizeof s.name) return RefusalReason::kInvalidValue;
  if (s.state < dofc_wire_NODE_STARTING || s.state > dofc_wire_NODE_FAILED) {
    return RefusalReason::kInvalidValue;
  }
  if (!pins_.Admit(std::string(s.name, len), writer)) return RefusalReason::kSecondWriter;
  return RefusalReason::kAccepted;
}

}  // namespace dofc::transport
