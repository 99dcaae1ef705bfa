#include "transport/refusal_log.hpp"

#include <fmt/format.h>

namespace dofc::transport {

void RefusalLog::Count(std::string_view topic, RefusalReason reason, dds_entity_t reader,
                       dds_instance_handle_t writer) {
  if (reason == RefusalReason::kAccepted) return;
  ++total_;
  ByReason* r = nullptr;
  for (ByReason& b : by_reason_) {
    if (b.topic == topic) r = &b;
  }
  if (r == nullptr) r = &by_reason_.emplace_back(ByReason{std::string(topic)});
  ++r->counts[static_cast<int>(reason)];
  for (ByWriter& w : by_writer_) {
    if (w.writer == writer && w.reason == reason && w.topic == topic) {
      ++w.count;
      return;
    }
  }
  if (by_writer_.size() >= kMaxWriters) return;
  auto [guid, partition] =
      reader != 0 ? DescribePublication(reader, writer)
                  : std::pair<std::string, std::string>{fmt::format("handle {}", writer), ""};
  by_writer_.push_back(
      {std::string(topic), reason, writer, std::move(guid), std::move(partition), 1});
}

uint64_t RefusalLog::count(const std::string& topic, RefusalReason reason) const {
  for (const ByReason& b : by_reason_) {
    if (topic == b.topic) return b.counts[static_cast<int>(reason)];
  }
  return 0;
}

nlohmann::json RefusalLog::Json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const ByReason& b : by_reason_) {
    for (int i = 0; i < kRefusalReasonCount; ++i) {
      if (b.counts[i] > 0) j[b.topic][ReasonName(static_cast<RefusalReason>(i))] = b.counts[i];
    }
  }
  return j;
}

nlohmann::json RefusalLog::WritersJson() const {
  nlohmann::json j = nlohmann::json::array();
  for (const ByWriter& w : by_writer_) {
    j.push_back({{"topic", w.topic},
                 {"reason", ReasonName(w.reason)},
                 {"writer", w.guid},
                 {"partition", w.partition},
                 {"count", w.count}});
  }
  return j;
}

std::pair<std::string, std::string> DescribePublication(dds_entity_t reader,
                                                        dds_instance_handle_t publication) {
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, publication);
  if (ep == nullptr) return {fmt::format("handle {}", publication), ""};
  std::string guid;
  for (size_t i = 0; i < sizeof ep->key.v; ++i) {
    guid += fmt::format("{:02x}", ep->key.v[i]);
    if (i == 3 || i == 7 || i == 11) guid += ':';
  }
  std::string partition;
  uint32_t n = 0;
  char** names = nullptr;
  if (ep->qos != nullptr && dds_qget_partition(ep->qos, &n, &names)) {
    for (uint32_t i = 0; i < n; ++i) {
      if (i > 0) partition += ',';
      partition += names[i];
      dds_free(names[i]);
    }
    dds_free(names);
  }
  dds_builtintopic_free_endpoint(ep);
  return {guid, partition};
}

bool PublicationMatched(dds_entity_t reader, dds_instance_handle_t publication) noexcept {
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, publication);
  if (ep == nullptr) return false;
  dds_builtintopic_free_endpoint(ep);
  return true;
}

}  // namespace dofc::transport
