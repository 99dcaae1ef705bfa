#pragma once

#include <dds/dds.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "transport/participant.hpp"

namespace dofc::transport {

/// Who else is on the domain, and who of them this participant ever talked to: every remote
/// participant discovered (the DCPSParticipant built-in topic) against the participants of the
/// endpoints matched with this process's readers and writers. With DDS Security a participant
/// that is discovered but never matched was refused: no valid certificate (unauthenticated, or
/// signed by another CA), or denied by access control; it can also be a participant of
/// another run in another partition of the same domain. Not thread-safe.
class ParticipantCensus {
 public:
  /// @throws TransportError if the built-in reader cannot be created.
  explicit ParticipantCensus(Participant& participant);
  ~ParticipantCensus();
  ParticipantCensus(const ParticipantCensus&) = delete;
  ParticipantCensus& operator=(const ParticipantCensus&) = delete;

  /// Records newly discovered participants and the participants behind the endpoints matched
  /// now with `readers` and `writers` (entities of this process). Never throws (failed calls
  /// are skipped); allocates, so call it at a low rate (e.g. with the status, not per step).
  void Poll(const std::vector<dds_entity_t>& readers, const std::vector<dds_entity_t>& writers);

  /// {"discovered", "matched", "rejected_participants", "rejected": ["guid", …],
  ///  "definition"}.
  nlohmann::json Report() const;

 private:
  static std::string Key(const dds_guid_t& g);
  dds_entity_t builtin_ = 0;
  std::string self_;
  std::set<std::string> discovered_, matched_;
};

}  // namespace dofc::transport
