#include "transport/transport_options.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>

#include <cstdlib>
#include <stdexcept>

namespace dofc::transport {
namespace {

void Append(std::string& list, const std::string& item) {
  if (item.empty()) return;
  if (!list.empty()) list += ',';
  list += item;
}

void RequireIpv4(const std::string& address) {
  in_addr a{};
  if (inet_pton(AF_INET, address.c_str(), &a) != 1) {
    throw std::invalid_argument(fmt::format(
        "DDS host configuration: '{}' is not an IPv4 address (expected dotted quad, e.g. "
        "10.0.0.2)",
        address));
  }
}

}  // namespace

std::string HostConfigXml(const std::string& address, const std::vector<std::string>& peers,
                          int max_participant_index) {
  RequireIpv4(address);
  std::string peer_xml;
  for (const auto& p : peers) {
    RequireIpv4(p);
    peer_xml += fmt::format("<Peer address=\"{}\"/>", p);
  }
  // Cyclone 0.10 syntax: General/Interfaces/NetworkInterface replaces the deprecated
  // General/NetworkInterfaceAddress. Without multicast, SPDP goes by unicast to the well-known
  // discovery ports of participant indices 0..MaxAutoParticipantIndex at each peer, so every
  // participant needs a fixed index (ParticipantIndex auto), not an ephemeral port.
  // Sizing/ReceiveBufferSize: see kReceiveBufferKiB.
  return fmt::format(
      "<CycloneDDS><Domain id=\"any\">"
      "<General>"
      "<Interfaces><NetworkInterface address=\"{}\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast>"
      "</General>"
      "<Discovery>"
      "<ParticipantIndex>auto</ParticipantIndex>"
      "<MaxAutoParticipantIndex>{}</MaxAutoParticipantIndex>"
      "<Peers>{}</Peers>"
      "</Discovery>"
      "<Sizing><ReceiveBufferSize>{}KiB</ReceiveBufferSize></Sizing>"
      "</Domain></CycloneDDS>",
      address, max_participant_index, peer_xml, kReceiveBufferKiB);
}

std::string BuildDomainConfig(const TransportOptions& options) {
  std::string config;
  if (options.loopback) {
    config = HostConfigXml("127.0.0.1", {"127.0.0.1"}, kMaxAutoParticipantIndex);
  } else if (const char* uri = std::getenv("CYCLONEDDS_URI"); uri != nullptr) {
    // dds_create_domain() with an explicit config ignores the environment, so honour it here.
    config = uri;
  }
  Append(config, options.config_xml);
  return config;
}

}  // namespace dofc::transport
