#include "transport/run_membership.hpp"

#include <utility>

#include "transport/run_key.hpp"

namespace dofc::transport {

RunMembership::RunMembership(std::string key, Lookup lookup)
    : expected_(key.empty() ? std::string() : RunKeyUserData(key)), lookup_(std::move(lookup)) {
  verdicts_.reserve(16);
  scratch_.reserve(64);
}

RunMembership RunMembership::ForReader(dds_entity_t reader, std::string key) {
  return RunMembership(
      std::move(key), [reader](dds_instance_handle_t writer, std::string* user_data) {
        dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, writer);
        if (ep == nullptr) return false;
        void* value = nullptr;
        size_t size = 0;
        user_data->clear();
        if (ep->qos != nullptr && dds_qget_userdata(ep->qos, &value, &size) && value != nullptr) {
          try {
            user_data->assign(static_cast<const char*>(value), size);
          } catch (...) {
            user_data->clear();  // a user data too large to copy is none of ours
          }
        }
        dds_free(value);
        dds_builtintopic_free_endpoint(ep);
        return true;
      });
}

RefusalReason RunMembership::Check(dds_instance_handle_t writer) noexcept {
  if (expected_.empty()) return RefusalReason::kAccepted;
  if (const auto it = verdicts_.find(writer); it != verdicts_.end()) {
    return it->second ? RefusalReason::kAccepted : RefusalReason::kNotOfThisRun;
  }
  ++lookups_;
  if (!lookup_ || !lookup_(writer, &scratch_)) {
    return RefusalReason::kUnknownWriter;  // not cached: looked up again next time
  }
  const bool ours = scratch_ == expected_;
  if (verdicts_.size() < kMaxCachedWriters) {
    try {
      verdicts_.emplace(writer, ours);
    } catch (...) {
      // Out of memory: not cached, looked up again next time; the verdict stands.
    }
  }
  return ours ? RefusalReason::kAccepted : RefusalReason::kNotOfThisRun;
}

}  // namespace dofc::transport
