#include "transport/participant.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <malloc.h>

#include <map>
#include <mutex>
#include <utility>

#include "transport/qos.hpp"
#include "transport/run_key.hpp"
#include "transport/transport_error.hpp"

namespace dofc::transport {
namespace {

// Domains this process created, reference counted by the Participants using them. Deleting a
// domain entity deletes every participant in it, so the last user deletes it.
struct DomainEntry {
  dds_entity_t handle = 0;
  int users = 0;
  std::string config;
};

std::mutex& RegistryMutex() {
  static std::mutex mutex;
  return mutex;
}

std::map<uint32_t, DomainEntry>& Registry() {
  static std::map<uint32_t, DomainEntry> registry;
  return registry;
}

// Cyclone's receive buffers (kReceiveBufferKiB each, packets carved out of them in order) are
// malloc'd as they fill and freed when their last packet is released. glibc serves the first
// from mmap, but once it is freed raises its mmap threshold above that size (its dynamic
// threshold) and serves the next ones from the receive thread's arena, where the holes freed
// buffers leave are split by small allocations, so the arena keeps taking fresh pages (issue 20:
// each process +1 to +3 MB over an hour). A fixed threshold at the buffer size (setting it turns
// the adjustment off) keeps every buffer in a mapping of its own, given back when freed. It
// applies to every allocation of that size in the process; the nodes make none per step.
void KeepReceiveBuffersMapped() {
  static const bool set = [] { return mallopt(M_MMAP_THRESHOLD, kReceiveBufferKiB * 1024) == 1; }();
  (void)set;
}

void AcquireDomain(uint32_t domain_id, const std::string& config) {
  KeepReceiveBuffersMapped();
  const std::lock_guard lock(RegistryMutex());
  auto& registry = Registry();
  if (auto it = registry.find(domain_id); it != registry.end()) {
    if (it->second.config != config) {
      throw TransportError(fmt::format(
          "Participant(domain {}): this process already uses domain {} with a different "
          "configuration; give every Participant of one domain the same loopback/config_xml",
          domain_id, domain_id));
    }
    ++it->second.users;
    return;
  }
  const dds_entity_t domain = dds_create_domain(domain_id, config.c_str());
  CheckDds(domain, "dds_create_domain", fmt::format("domain {}", domain_id),
           domain == DDS_RETCODE_PRECONDITION_NOT_MET
               ? "the domain already exists in this process (created outside dofc::transport?)"
               : "check TransportOptions::config_xml / CYCLONEDDS_URI; Cyclone prints the "
                 "rejected configuration element on stderr");
  registry.emplace(domain_id, DomainEntry{domain, 1, config});
}

void ReleaseDomain(uint32_t domain_id) noexcept {
  const std::lock_guard lock(RegistryMutex());
  auto& registry = Registry();
  auto it = registry.find(domain_id);
  if (it == registry.end()) return;
  if (--it->second.users == 0) {
    // Nothing useful to do with a failure while tearing down.
    (void)dds_delete(it->second.handle);
    registry.erase(it);
  }
}

}  // namespace

Participant::Participant(const TransportOptions& options)
    : domain_id_(options.domain_id), partition_(options.partition), run_key_(options.run_key) {
  if (!run_key_.empty() && !IsRunKey(run_key_)) {
    throw TransportError(fmt::format(
        "Participant: run key of {} characters is not a run key: expected {} hex digits "
        "(NewRunKey)",
        run_key_.size(), kRunKeyHexDigits));
  }
  if (options.domain_id > kMaxDomainId) {
    throw TransportError(fmt::format(
        "Participant: domain id {} is above {}, the highest whose DDSI ports fit in 16 bits; "
        "choose a domain id in 0..{}",
        options.domain_id, kMaxDomainId, kMaxDomainId));
  }
  AcquireDomain(domain_id_, BuildDomainConfig(options));
  holds_domain_ = true;
  try {
    const std::string where = fmt::format("domain {}", domain_id_);
    Qos participant_qos;
    if (options.security.enabled()) {
      AddSecurityProperties(participant_qos.get(), options.security);
      secure_ = true;
    }
    participant_ = CheckDds(
        dds_create_participant(domain_id_, participant_qos.get(), nullptr),
        "dds_create_participant", where,
        secure_ ? fmt::format("DDS Security with certificate {}: check that the files exist, "
                              "that the certificate is signed by the identity CA and valid now, "
                              "and that the permissions grant this domain (Cyclone logs the "
                              "reason on stderr)",
                              options.security.identity_certificate)
                : std::string());
    Qos qos;
    if (!partition_.empty()) dds_qset_partition1(qos.get(), partition_.c_str());
    const std::string scoped = fmt::format("{}, partition '{}'", where, partition_);
    publisher_ = CheckDds(dds_create_publisher(participant_, qos.get(), nullptr),
                          "dds_create_publisher", scoped);
    subscriber_ = CheckDds(dds_create_subscriber(participant_, qos.get(), nullptr),
                           "dds_create_subscriber", scoped);
  } catch (...) {
    Reset();
    throw;
  }
}

Participant::~Participant() { Reset(); }

namespace {

// The publisher or subscriber of `participant` in `partition` from `cache`, created on first use.
// Several partitions share one cache entry keyed by their names joined with '\n' (a character
// no partition name of ours holds).
dds_entity_t InPartition(std::map<std::string, dds_entity_t>& cache,
                         const std::vector<std::string>& partitions,
                         dds_entity_t (*create)(dds_entity_t, const dds_qos_t*,
                                                const dds_listener_t*),
                         dds_entity_t participant, const char* call, uint32_t domain_id) {
  const std::string key = fmt::format("{}", fmt::join(partitions, "\n"));
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  std::vector<const char*> names;
  names.reserve(partitions.size());
  for (const auto& p : partitions) names.push_back(p.c_str());
  Qos qos;
  dds_qset_partition(qos.get(), static_cast<uint32_t>(names.size()), names.data());
  const dds_entity_t e =
      CheckDds(create(participant, qos.get(), nullptr), call,
               fmt::format("domain {}, partition '{}'", domain_id, fmt::join(partitions, "', '")));
  cache.emplace(key, e);
  return e;
}

}  // namespace

dds_entity_t Participant::PublisherIn(const std::string& partition) {
  return InPartition(extra_publishers_, {partition}, &dds_create_publisher, participant_,
                     "dds_create_publisher", domain_id_);
}

dds_entity_t Participant::SubscriberIn(const std::string& partition) {
  return InPartition(extra_subscribers_, {partition}, &dds_create_subscriber, participant_,
                     "dds_create_subscriber", domain_id_);
}

dds_entity_t Participant::SubscriberIn(const std::vector<std::string>& partitions) {
  return InPartition(extra_subscribers_, partitions, &dds_create_subscriber, participant_,
                     "dds_create_subscriber", domain_id_);
}

Participant::Participant(Participant&& other) noexcept
    : domain_id_(other.domain_id_),
      holds_domain_(std::exchange(other.holds_domain_, false)),
      secure_(other.secure_),
      partition_(std::move(other.partition_)),
      run_key_(std::move(other.run_key_)),
      participant_(std::exchange(other.participant_, 0)),
      publisher_(std::exchange(other.publisher_, 0)),
      subscriber_(std::exchange(other.subscriber_, 0)),
      extra_publishers_(std::move(other.extra_publishers_)),
      extra_subscribers_(std::move(other.extra_subscribers_)) {}

Participant& Participant::operator=(Participant&& other) noexcept {
  if (this != &other) {
    Reset();
    domain_id_ = other.domain_id_;
    holds_domain_ = std::exchange(other.holds_domain_, false);
    secure_ = other.secure_;
    partition_ = std::move(other.partition_);
    run_key_ = std::move(other.run_key_);
    participant_ = std::exchange(other.participant_, 0);
    publisher_ = std::exchange(other.publisher_, 0);
    subscriber_ = std::exchange(other.subscriber_, 0);
    extra_publishers_ = std::move(other.extra_publishers_);
    extra_subscribers_ = std::move(other.extra_subscribers_);
  }
  return *this;
}

void Participant::Reset() noexcept {
  if (participant_ > 0) {
    // Deletes publisher, subscriber and all topics, readers, writers and conditions under it.
    (void)dds_delete(participant_);
  }
  participant_ = publisher_ = subscriber_ = 0;
  extra_publishers_.clear();
  extra_subscribers_.clear();
  if (holds_domain_) {
    ReleaseDomain(domain_id_);
    holds_domain_ = false;
  }
}

}  // namespace dofc::transport
