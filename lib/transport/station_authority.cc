#include "transport/station_authority.hpp"

#include <cstdlib>
#include <limits>

#include "transport/topics.hpp"

namespace dofc::transport {

StationAuthority::StationAuthority(dds_entity_t reader, std::string run_partition,
                                   bool allow_any_station)
    : reader_(reader), run_partition_(std::move(run_partition)), allow_any_(allow_any_station) {}

uint32_t StationAuthority::EntitledStation(dds_instance_handle_t publication,
                                           std::string* partition, bool* known) const {
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader_, publication);
  *known = ep != nullptr;
  if (ep == nullptr) return 0;
  uint32_t n = 0;
  char** names = nullptr;
  uint32_t station = 0;
  if (ep->qos != nullptr && dds_qget_partition(ep->qos, &n, &names) && n == 1) {
    *partition = names[0];
    const std::string prefix = run_partition_ + "/station-";
    if (*partition == AnyStationPartition(run_partition_)) {
      station = std::numeric_limits<uint32_t>::max();
    } else if (partition->rfind(prefix, 0) == 0) {
      const std::string digits = partition->substr(prefix.size());
      char* end = nullptr;
      const unsigned long v = std::strtoul(digits.c_str(), &end, 10);
      if (!digits.empty() && end != nullptr && *end == '\0' && v > 0 && v < 1000000) {
        station = static_cast<uint32_t>(v);
      }
    }
  } else if (n > 1) {
    *partition = "(several partitions)";
  }
  for (uint32_t i = 0; i < n; ++i) dds_free(names[i]);
  dds_free(names);
  dds_builtintopic_free_endpoint(ep);
  return station;
}

RefusalReason StationAuthority::Check(dds_instance_handle_t publication,
                                     uint32_t station) noexcept {
  auto it = writers_.find(publication);
  if (it == writers_.end()) {
    Writer w;
    bool known = false;
    w.station = EntitledStation(publication, &w.partition, &known);
    if (!known) {
      ++rejected_;
      return RefusalReason::kUnknownWriter;  // not cached: looked up again next time
    }
    it = writers_.emplace(publication, std::move(w)).first;
  }
  const Writer& w = it->second;
  const bool ok =
      w.station == station || (allow_any_ && w.station == std::numeric_limits<uint32_t>::max());
  if (ok) return RefusalReason::kAccepted;
  ++rejected_;
  for (Refusal& r : refusals_) {
    if (r.partition == w.partition && r.claimed_station == station) {
      ++r.count;
      return RefusalReason::kWrongPartition;
    }
  }
  if (refusals_.size() < 64) refusals_.push_back({w.partition, station, 1});
  return RefusalReason::kWrongPartition;
}

nlohmann::json StationAuthority::Report() const {
  nlohmann::json writers = nlohmann::json::array();
  for (const Refusal& r : refusals_) {
    writers.push_back(
        {{"partition", r.partition}, {"claimed_station", r.claimed_station}, {"count", r.count}});
  }
  return {{"rejected", rejected_}, {"writers", writers}};
}

}  // namespace dofc::transport
