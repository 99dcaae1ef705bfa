#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <functional>
#include <string>
#include <unordered_map>

#include "transport/refusal_reason.hpp"

namespace dofc::transport {

/// Decides, for a reader of a plain run, whether the writer of a sample is one of the run's own
/// nodes: its USER_DATA QoS must be RunKeyUserData(key) (run_key.hpp) of the run's key, which
/// every writer of a Participant with TransportOptions::run_key carries and which `dofc testbed
/// run` hands to its nodes out of band (kRunKeyVariable). This closes what writer pins
/// (WriterPins) alone cannot: a writer that is first on a key before the run's own node (an
/// intruder, a stale node of an earlier run, a second testbed in the same partition) is
/// refused, never pinned.
///
/// What it is not: the key travels in the clear in DDS discovery (SEDP), so anyone who can
/// capture the run's traffic can copy it. It stops first-come takeover, stale nodes and
/// cross-talk, not an eavesdropper: that is what DDS Security (--secure) is for.
///
/// A writer's user data is looked up once per publication handle and the verdict cached; a
/// writer the reader does not list yet (its sample overtook discovery) is refused as
/// kUnknownWriter and looked up again at its next sample, never cached as foreign. Not
/// thread-safe; Check never throws and, after a writer's first sight, does not allocate.
class RunMembership {
 public:
  /// Looks up the USER_DATA of publication `writer` into `user_data`; returns false if the
  /// reader does not (yet) list it. Must not throw.
  using Lookup = std::function<bool(dds_instance_handle_t writer, std::string* user_data)>;

  /// Cached verdicts at most (a reader sees a handful of writers; beyond this, writers are looked
  /// up at every sample rather than the cache growing without bound).
  static constexpr size_t kMaxCachedWriters = 1024;

  /// @param key the run's key (IsRunKey); empty: every writer is of the run (no check; a secure
  ///   run, whose identities already authenticate writers).
  /// @param lookup where writers' user data comes from (ForReader: the reader's matched
  ///   publications).
  RunMembership(std::string key, Lookup lookup);

  /// The membership check of the writers of `reader`'s samples
  /// (dds_get_matched_publication_data).
  static RunMembership ForReader(dds_entity_t reader, std::string key);

  /// kAccepted if `writer` carries the run's key (or there is no key), kNotOfThisRun if it
  /// carries none or another, kUnknownWriter if the reader does not list it yet.
  RefusalReason Check(dds_instance_handle_t writer) noexcept;

  /// Whether there is a key to check.
  bool enabled() const { return !expected_.empty(); }
  /// User-data look-ups made so far (one per writer, plus one per sample of a writer not yet
  /// discovered or beyond kMaxCachedWriters).
  uint64_t lookups() const { return lookups_; }

 private:
  std::string expected_;  // RunKeyUserData(key); empty: no check
  Lookup lookup_;
  std::unordered_map<dds_instance_handle_t, bool> verdicts_;  // writer -> of this run
  std::string scratch_;
  uint64_t lookups_ = 0;
};

}  // namespace dofc::transport
