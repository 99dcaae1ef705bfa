#include "transport/participant_census.hpp"

#include <fmt/format.h>

#include <array>

#include "transport/transport_error.hpp"

namespace dofc::transport {

ParticipantCensus::ParticipantCensus(Participant& participant) {
  builtin_ = CheckDds(
      dds_create_reader(participant.handle(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr),
      "dds_create_reader", "DCPSParticipant");
  dds_guid_t self{};
  if (dds_get_guid(participant.handle(), &self) == DDS_RETCODE_OK) self_ = Key(self);
}

ParticipantCensus::~ParticipantCensus() {
  if (builtin_ > 0) (void)dds_delete(builtin_);
}

std::string ParticipantCensus::Key(const dds_guid_t& g) {
  std::string s;
  for (size_t i = 0; i < 16; ++i) {
    s += fmt::format("{:02x}", g.v[i]);
    if (i % 4 == 3 && i < 15) s += ':';
  }
  return s;
}

void ParticipantCensus::Poll(const std::vector<dds_entity_t>& readers,
                             const std::vector<dds_entity_t>& writers) {
  std::array<void*, 16> samples{};
  std::array<dds_sample_info_t, 16> infos{};
  for (int round = 0; round < 16; ++round) {
    const dds_return_t n =
        dds_take(builtin_, samples.data(), infos.data(), samples.size(), samples.size());
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[static_cast<size_t>(i)].valid_data) continue;
      const auto* p =
          static_cast<const dds_builtintopic_participant_t*>(samples[static_cast<size_t>(i)]);
      const std::string k = Key(p->key);
      if (k != self_) discovered_.insert(k);
    }
    dds_return_loan(builtin_, samples.data(), n);
  }
  // The participants behind the endpoints matched with ours.
  std::array<dds_instance_handle_t, 128> handles{};
  auto note = [&](dds_entity_t e, auto matched, auto data) {
    const dds_return_t n = matched(e, handles.data(), handles.size());
    for (dds_return_t i = 0; i < n && i < static_cast<dds_return_t>(handles.size()); ++i) {
      dds_builtintopic_endpoint_t* ep = data(e, handles[static_cast<size_t>(i)]);
      if (ep == nullptr) continue;
      if (const std::string k = Key(ep->participant_key); k != self_) matched_.insert(k);
      dds_builtintopic_free_endpoint(ep);
    }
  };
  for (dds_entity_t r : readers) {
    note(r, &dds_get_matched_publications, &dds_get_matched_publication_data);
  }
  for (dds_entity_t w : writers) {
    note(w, &dds_get_matched_subscriptions, &dds_get_matched_subscription_data);
  }
}

nlohmann::json ParticipantCensus::Report() const {
  nlohmann::json rejected = nlohmann::json::array();
  for (const auto& k : discovered_) {
    if (matched_.count(k) == 0) rejected.push_back(k);
  }
  return {{"discovered", discovered_.size()},
          {"matched", matched_.size()},
          {"rejected_participants", rejected.size()},
          {"rejected", rejected},
          {"definition",
           "participants discovered on the domain (DCPSParticipant) that no endpoint of this "
           "node was ever matched with: with DDS Security, refused for want of a valid "
           "certificate or by access control (or of another run in another partition)"}};
}

}  // namespace dofc::transport
