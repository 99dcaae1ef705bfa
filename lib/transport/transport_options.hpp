#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "transport/security_files.hpp"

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
  /// DDS Security material of this participant (authentication, access control, encryption
  /// with Cyclone's builtin plugins). Default: none (security off).
  SecurityFiles security;
  /// The run's key (run_key.hpp; 32 hex digits) or empty. Not empty: every writer of the
  /// participant carries RunKeyUserData(run_key) in its USER_DATA QoS, by which the run's
  /// readers (RunMembership) tell the run's own nodes from other writers in its partition.
  std::string run_key;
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

/// Size of one of Cyclone's receive buffers [KiB] (Sizing/ReceiveBufferSize; Cyclone's default
/// 1 MiB). Each receive thread carves the packets it reads sequentially out of its current
/// buffer and takes a new one when less than a chunk (Sizing/ReceiveBufferChunkSize, 128 KiB)
/// is left; a buffer is freed when its last packet is released. Resident memory therefore grows
/// by the pages of a buffer as they are first written: at the ~4 kB/s a discovery socket reads,
/// a 1 MiB buffer took ~4 min to fill and each process rose ~2 MB over its first ~20 min
/// (issue 20's soak); 256 KiB bounds that to a few hundred kB within about a minute.
inline constexpr int kReceiveBufferKiB = 256;

/// Participant indices per host in a multi-host run (HostConfigXml): one node per host, plus a
/// launcher or tool beside it.
inline constexpr int kMaxHostParticipantIndex = 7;

/// The Cyclone configuration of one host of a multi-host run: bound to the IPv4 `address` only,
/// AllowMulticast false, SPDP by unicast to every address of `peers` (the other hosts; may
/// include this one) at participant indices 0..max_participant_index, ParticipantIndex auto,
/// receive buffers of kReceiveBufferKiB. The loopback configuration is HostConfigXml("127.0.0.1",
/// {"127.0.0.1"}, kMaxAutoParticipantIndex). deploy/cyclone/host.xml is the same document as a
/// template.
/// @throws std::invalid_argument if an address is not dotted-quad IPv4 (names the address).
std::string HostConfigXml(const std::string& address, const std::vector<std::string>& peers,
                          int max_participant_index = kMaxHostParticipantIndex);

}  // namespace dofc::transport
