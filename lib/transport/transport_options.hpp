#pragma once

#include <cstdint>
#include <string>

namespace dofc::transport {

/// How a process joins the DDS data space. One Participant per process (DESIGN.md §2); every
/// run is isolated by its own domain id and/or partition.
struct TransportOptions {
  /// DDS domain id. With the default DDSI port mapping (base 7400, domain gain 250) the highest
  /// usable id is 232; Participant rejects larger ids with a TransportError.
  uint32_t domain_id = 0;
  /// Publisher and subscriber partition. Empty: the default partition ("").
  std::string partition;
  /// true: bind to 127.0.0.1 only, multicast off, SPDP unicast to peer 127.0.0.1 with
  /// ParticipantIndex auto (so processes on this host find each other without multicast), and
  /// CYCLONEDDS_URI is ignored. false: Cyclone's defaults, overridden by CYCLONEDDS_URI if set.
  bool loopback = true;
  /// Extra Cyclone configuration (XML fragment(s), or file://… URIs, comma separated) applied
  /// after everything else, so it overrides. Empty: none.
  std::string config_xml;
};

/// Highest participant index handed out with ParticipantIndex=auto in loopback mode: indices
/// 0..kMaxAutoParticipantIndex, i.e. 64 participants per domain on one host (the testbed needs
/// about 40: plant, coordinator, recorder, launcher and one per S/A pair).
inline constexpr int kMaxAutoParticipantIndex = 63;

/// Highest domain id whose DDSI ports (7400 + 250 d + 2 i + 11, i <= kMaxAutoParticipantIndex)
/// still fit in 16 bits.
inline constexpr uint32_t kMaxDomainId = 232;

/// The Cyclone configuration string for dds_create_domain(): a comma-separated list of XML
/// fragments / file URIs, later entries overriding earlier ones.
/// - loopback: "<CycloneDDS><Domain id="any">…127.0.0.1…</Domain></CycloneDDS>" (interface
///   127.0.0.1, AllowMulticast false, Peers 127.0.0.1, ParticipantIndex auto,
///   MaxAutoParticipantIndex kMaxAutoParticipantIndex), then `config_xml`.
/// - not loopback: the value of CYCLONEDDS_URI if set, then `config_xml`; "" (Cyclone defaults)
///   when both are empty.
/// Pure apart from reading CYCLONEDDS_URI; never throws except std::bad_alloc. Whether the
/// string parses is only known when the domain is created (Participant throws then).
std::string BuildDomainConfig(const TransportOptions& options);

}  // namespace dofc::transport
