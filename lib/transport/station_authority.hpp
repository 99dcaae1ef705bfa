#pragma once

#include "transport/refusal_reason.hpp"

#include <dds/dds.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <unordered_map>
#include <vector>

namespace dofc::transport {

/// Decides, for the readers of dofc/command, whether the writer of a sample may command the
/// station the sample names: the writer's publisher partition must be
/// StationPartition(run, station) (topics.hpp). DDS Security's access control grants pair i
/// only the partition of station i, so with security this binds every command to the
/// certificate of its station's pair; without security it still refuses a pair's command for
/// another station (a configuration error). Commands from AnyStationPartition (bag play, tools)
/// are accepted only if `allow_any_station`.
///
/// The writer's partition is looked up once per publication handle
/// (dds_get_matched_publication_data) and cached; a writer the reader does not list yet (its
/// sample overtook discovery) is refused as unknown and looked up again at its next sample,
/// never cached as unentitled. Not thread-safe; Check and Allows never throw.
class StationAuthority {
 public:
  /// @param reader the command reader (its matched publications are looked up).
  StationAuthority(dds_entity_t reader, std::string run_partition, bool allow_any_station);

  /// kAccepted if the writer `publication` may command `station`, kWrongPartition if its
  /// partition does not entitle it, kUnknownWriter if it is not (yet) a matched publication;
  /// counts refusals.
  RefusalReason Check(dds_instance_handle_t publication, uint32_t station) noexcept;
  bool Allows(dds_instance_handle_t publication, uint32_t station) noexcept {
    return Check(publication, station) == RefusalReason::kAccepted;
  }

  /// Commands refused so far.
  uint64_t rejected() const { return rejected_; }
  /// {"rejected": N, "writers": [{"partition", "claimed_station", "count"}]}.
  nlohmann::json Report() const;

 private:
  // The station a writer's partition entitles it to; 0: none (not a station partition),
  // UINT32_MAX: any station.
  // `known` false: the reader does not list the publication (yet).
  uint32_t EntitledStation(dds_instance_handle_t publication, std::string* partition,
                           bool* known) const;

  struct Writer {
    uint32_t station = 0;
    std::string partition;
  };
  dds_entity_t reader_;
  std::string run_partition_;
  bool allow_any_;
  std::unordered_map<dds_instance_handle_t, Writer> writers_;
  struct Refusal {
    std::string partition;
    uint32_t claimed_station;
    uint64_t count;
  };
  std::vector<Refusal> refusals_;
  uint64_t rejected_ = 0;
};

}  // namespace dofc::transport
