#include "transport/transport_options.hpp"

#include <cstdlib>

#include <fmt/format.h>

namespace dofc::transport {
namespace {

void Append(std::string& list, const std::string& item) {
  if (item.empty()) return;
  if (!list.empty()) list += ',';
  list += item;
}

}  // namespace

std::string BuildDomainConfig(const TransportOptions& options) {
  std::string config;
  if (options.loopback) {
    // Cyclone 0.10 syntax: General/Interfaces/NetworkInterface replaces the deprecated
    // General/NetworkInterfaceAddress. Without multicast, SPDP goes by unicast to the well-known
    // discovery ports of participant indices 0..MaxAutoParticipantIndex at each peer, so every
    // participant needs a fixed index (ParticipantIndex auto), not an ephemeral port.
    config = fmt::format(
        "<CycloneDDS><Domain id=\"any\">"
        "<General>"
        "<Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast>"
        "</General>"
        "<Discovery>"
        "<ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>{}</MaxAutoParticipantIndex>"
        "<Peers><Peer address=\"127.0.0.1\"/></Peers>"
        "</Discovery>"
        "</Domain></CycloneDDS>",
        kMaxAutoParticipantIndex);
  } else if (const char* uri = std::getenv("CYCLONEDDS_URI"); uri != nullptr) {
    // dds_create_domain() with an explicit config ignores the environment, so honour it here.
    config = uri;
  }
  Append(config, options.config_xml);
  return config;
}

}  // namespace dofc::transport
