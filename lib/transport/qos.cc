#include "transport/qos.hpp"

#include "transport/transport_error.hpp"

namespace dofc::transport {

Qos::Qos() : qos_(dds_create_qos()) {
  if (!qos_) throw TransportError("dds_create_qos(): returned null (out of memory)");
}

Qos::Qos(const Qos& other) : Qos() {
  if (other.qos_) CheckDds(dds_copy_qos(qos_.get(), other.qos_.get()), "dds_copy_qos", "qos");
}

Qos& Qos::operator=(const Qos& other) {
  if (this != &other) {
    Qos copy(other);
    *this = std::move(copy);
  }
  return *this;
}

}  // namespace dofc::transport
