#pragma once

#include <memory>

#include <dds/dds.h>

namespace dofc::transport {

/// Owning handle of a Cyclone QoS object (dds_create_qos / dds_delete_qos). Copyable (deep copy
/// with dds_copy_qos) and movable; a moved-from Qos holds nullptr, which Cyclone reads as
/// "defaults" wherever a QoS pointer is accepted.
class Qos {
 public:
  /// An empty QoS (every policy unset, i.e. Cyclone defaults).
  /// @throws TransportError if dds_create_qos returns nullptr (out of memory).
  Qos();
  /// @throws TransportError if dds_copy_qos fails.
  Qos(const Qos& other);
  Qos& operator=(const Qos& other);
  Qos(Qos&&) noexcept = default;
  Qos& operator=(Qos&&) noexcept = default;
  ~Qos() = default;

  dds_qos_t* get() { return qos_.get(); }
  const dds_qos_t* get() const { return qos_.get(); }

 private:
  struct Deleter {
    void operator()(dds_qos_t* qos) const { dds_delete_qos(qos); }
  };
  std::unique_ptr<dds_qos_t, Deleter> qos_;
};

}  // namespace dofc::transport
