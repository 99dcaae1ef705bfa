#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "transport/transport_options.hpp"

namespace dofc::transport {

/// One process's membership of a DDS domain: the domain (created explicitly from
/// BuildDomainConfig(options), so CYCLONEDDS_URI is not needed), a domain participant, and one
/// publisher and one subscriber in `options.partition`. RAII: the destructor deletes the
/// participant with everything created under it (topics, readers, writers, conditions) and the
/// domain once no Participant of this process uses it any more. Non-copyable, movable (a
/// moved-from Participant holds no entities; only its destructor and assignment are valid).
///
/// The first Participant of a process fixes glibc's mmap threshold at Cyclone's receive buffer
/// size (mallopt M_MMAP_THRESHOLD = kReceiveBufferKiB KiB), so that freed receive buffers go
/// back to the system instead of fragmenting a heap arena.
///
/// Several Participants of one process may share a domain id if their configuration strings are
/// equal (the domain is reference counted). Create Participants only after any fork() that does
/// not exec: Cyclone's threads do not survive fork.
class Participant {
 public:
  /// Creates domain, participant, publisher and subscriber.
  /// @throws TransportError if domain_id > kMaxDomainId, if this process already has the domain
  ///   with a different configuration, or if any dds_create_* call fails (the message names it;
  ///   for a configuration error Cyclone also prints the offending element on stderr).
  explicit Participant(const TransportOptions& options);
  ~Participant();

  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  Participant(Participant&& other) noexcept;
  Participant& operator=(Participant&& other) noexcept;

  /// The domain participant entity (parent of topics); 0 after a move.
  dds_entity_t handle() const { return participant_; }
  /// Parent for writers (carries the partition).
  dds_entity_t publisher() const { return publisher_; }
  /// Parent for readers (carries the partition).
  dds_entity_t subscriber() const { return subscriber_; }
  uint32_t domain_id() const { return domain_id_; }
  /// The partition of publisher and subscriber ("" = default partition).
  const std::string& partition() const { return partition_; }
  /// A publisher in `partition` instead of the run's (created on first use, then reused; owned
  /// by the participant). Used for the per-station command partitions (topics.hpp).
  /// @throws TransportError if dds_create_publisher fails.
  dds_entity_t PublisherIn(const std::string& partition);
  /// A subscriber in `partition` (may hold DDS wildcards '*' and '?'), as PublisherIn.
  /// @throws TransportError if dds_create_subscriber fails.
  dds_entity_t SubscriberIn(const std::string& partition);
  /// A subscriber in every partition of `partitions` (a reader there matches writers in any
  /// of them), as PublisherIn. Precondition: not empty.
  /// @throws TransportError if dds_create_subscriber fails.
  dds_entity_t SubscriberIn(const std::vector<std::string>& partitions);
  /// Whether this participant was created with DDS Security (TransportOptions::security).
  bool secure() const { return secure_; }
  /// The run key its writers carry in USER_DATA (TransportOptions::run_key); empty: none.
  const std::string& run_key() const { return run_key_; }

 private:
  void Reset() noexcept;

  uint32_t domain_id_ = 0;
  bool holds_domain_ = false;
  bool secure_ = false;
  std::string partition_;
  std::string run_key_;
  dds_entity_t participant_ = 0;
  dds_entity_t publisher_ = 0;
  dds_entity_t subscriber_ = 0;
  std::map<std::string, dds_entity_t> extra_publishers_;
  std::map<std::string, dds_entity_t> extra_subscribers_;
};

}  // namespace dofc::transport
