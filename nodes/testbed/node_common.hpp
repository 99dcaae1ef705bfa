#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "dofc.h"
#include "transport/clock.hpp"
#include "transport/endpoint.hpp"
#include "transport/fault_injector.hpp"
#include "transport/participant.hpp"
#include "transport/refusal_log.hpp"
#include "transport/run_membership.hpp"
#include "transport/status_validator.hpp"

namespace dofc::nodes {

/// Where a node joins the run: domain and partition (unique per run), loopback by default.
struct JoinOptions {
  uint32_t domain_id = 0;
  std::string partition;
  bool all_interfaces = false;  ///< Not loopback: Cyclone defaults / CYCLONEDDS_URI.
  double xmit_loss = 0.0;       ///< Cyclone XmitLossiness fraction (0: off).
  std::string faults_path;      ///< faults.json; empty: no fault injection.
  /// Bind to this IPv4 address only, multicast off (a host of a multi-host run, or a network
  /// namespace). Empty: loopback (or all interfaces).
  std::string interface_address;
  /// Unicast discovery peers (IPv4 addresses of the other hosts) with --interface.
  std::vector<std::string> peers;
  /// DDS Security material made by `dofc security init`; empty: security off.
  std::string secure_dir;
  /// The identity under secure_dir ("plant", "sa-2", …); empty: the node's own name.
  std::string identity;
  /// @param self the node's name, the default identity.
  /// The run key comes from the environment (transport::kRunKeyVariable, DOFC_RUN_KEY), which
  /// `dofc testbed run` sets for its nodes; a plain run's loop nodes (NeedsRunKey) need it.
  /// @throws std::invalid_argument if the security material of the identity is missing.
  /// @throws model::InputError naming DOFC_RUN_KEY if it is set but malformed, or unset for a
  ///   node that needs it without --secure.
  transport::TransportOptions transport(const std::string& self = "") const;
  /// The fault injector of node `self` from faults_path, or null when there is none.
  /// @throws std::invalid_argument naming the file and entry if the plan is bad.
  std::unique_ptr<transport::FaultInjector> MakeInjector(const std::string& self) const;
};
void AddJoinOptions(CLI::App* app, JoinOptions& o);

/// Whether node `node` needs the run key in a plain run: the plant, the coordinator and the
/// pairs (whose samples the others admit only with it). The recorder and tools may run without
/// (they are told, on stderr, that a run's nodes refuse what they publish).
bool NeedsRunKey(const std::string& node);

/// The key a node's readers check writers against (RunMembership): the run's key in a plain
/// run; empty (no check) with DDS Security, where the identities and partition permissions
/// decide who may write (and a secure deployment's units carry no key).
inline const std::string& MembershipKey(const transport::Participant& participant) {
  static const std::string kNone;
  return participant.secure() ? kNone : participant.run_key();
}

/// Set by SIGINT/SIGTERM; loops poll it.
std::atomic<bool>& StopRequested();
void InstallStopHandlers();
/// Installs `handler` for each of `signals` (sigaction: empty mask, no flags). Never throws.
void InstallSignalHandler(void (*handler)(int), std::initializer_list<int> signals);

/// The wall clock stamped into samples (transport/clock.hpp).
using transport::NowRealtimeNs;
/// Sleeps until `t_ns` on CLOCK_MONOTONIC (transport::NowMonotonicNs), or until a signal arrives
/// with StopRequested() set.
void SleepUntilMonotonicNs(int64_t t_ns);

/// Blocks until `reader` has data or `timeout` passes (a DDS waitset on a read condition).
class DataWait {
 public:
  explicit DataWait(dds_entity_t participant);
  ~DataWait();
  DataWait(const DataWait&) = delete;
  DataWait& operator=(const DataWait&) = delete;
  void Attach(dds_entity_t reader);
  /// Returns true when some attached reader has data.
  bool Wait(std::chrono::nanoseconds timeout);

 private:
  dds_entity_t waitset_ = 0;
};

/// Publishes this node's NodeStatus.
class StatusPublisher {
 public:
  StatusPublisher(transport::Participant& p, std::string name);
  /// Publishes this node's status; `detail` is cut to its 255-byte bound. `progress`: the
  /// plant's live figures (its loop's statuses); zero, the default, in every other status.
  void Publish(dofc_wire_NodeState state, int64_t step, uint32_t epoch, const std::string& detail,
               const dofc_wire_NodeProgress& progress = {});
  /// Waits until every matched reader acknowledged what was published, or `timeout`.
  void Flush(std::chrono::nanoseconds timeout) { writer_.WaitForAcks(timeout); }
  dds_entity_t handle() const { return writer_.handle(); }
  /// Publishes that Cyclone refused (dds_write failed).
  uint64_t failures() const { return failures_; }

 private:
  transport::Writer<dofc_wire_NodeStatus> writer_;
  std::string name_;
  uint64_t failures_ = 0;
};

/// Whether a node may act on the status sample `s`: a sample without data (liveliness lost,
/// disposed) carries only its key and passes (a not-alive one from the pinned writer also
/// releases the name's pin: StatusValidator::NotAlive); the others must pass `check`, and a refusal
/// is counted in `log` under dofc/status and the writer (taken by `reader`). Before all that, if
/// `membership` is not null, the writer must be one of the run's (RunMembership), or the sample,
/// with or without data, is refused (counted only with data). Never throws except
/// std::bad_alloc.
bool AcceptStatus(transport::StatusValidator& check, transport::RunMembership* membership,
                  transport::RefusalLog& log, dds_entity_t reader, const dofc_wire_NodeStatus& s,
                  const dds_sample_info_t& info);

/// The still-matched test of a validator's writer pins (transport::WriterPins) for the writers
/// of `reader`: whether writer `w` is still matched with it (transport::PublicationMatched).
inline auto MatchedBy(dds_entity_t reader) {
  return [reader](dds_instance_handle_t w) { return transport::PublicationMatched(reader, w); };
}

/// Copies a string into a bounded IDL char array.
template <size_t N>
void CopyBounded(char (&dst)[N], const std::string& src) {
  const size_t n = std::min(src.size(), N - 1);
  src.copy(dst, n);
  dst[n] = '\0';
}

}  // namespace dofc::nodes
