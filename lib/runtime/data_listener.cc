#include "runtime/data_listener.hpp"

#include <fmt/format.h>

#include <cstdlib>
#include <stdexcept>

namespace dofc::runtime {

DataListener::DataListener(dds_entity_t reader, const std::string& topic_name,
                           std::function<void()> on_data)
    : reader_(reader), on_data_(std::move(on_data)) {
  listener_ = dds_create_listener(this);
  if (listener_ == nullptr) {
    throw std::runtime_error(fmt::format("dds_create_listener for {}: out of memory", topic_name));
  }
  dds_lset_data_available(listener_, &DataListener::Trampoline);
  const dds_return_t rc = dds_set_listener(reader_, listener_);
  if (rc != DDS_RETCODE_OK) {
    dds_delete_listener(listener_);
    throw std::runtime_error(
        fmt::format("dds_set_listener on the {} reader: {}", topic_name, dds_strretcode(rc)));
  }
}

DataListener::~DataListener() {
  // Cyclone waits for a callback in progress before the listener is replaced.
  (void)dds_set_listener(reader_, nullptr);
  dds_delete_listener(listener_);
}

void DataListener::Trampoline(dds_entity_t, void* arg) {
  static_cast<DataListener*>(arg)->on_data_();
}

DataListener::Reaction DataListener::FromEnvironment() {
  const char* v = std::getenv(kVariable);
  if (v == nullptr || std::string(v).empty() || std::string(v) == "listener") {
    return Reaction::kListener;
  }
  if (std::string(v) == "waitset") return Reaction::kWaitSet;
  throw std::invalid_argument(fmt::format(
      "{} is '{}', expected 'listener' or 'waitset' (or unset: listener)", kVariable, v));
}

}  // namespace dofc::runtime
