#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "transport/clock.hpp"
#include "transport/endpoint.hpp"
#include "transport/fault_injector.hpp"
#include "transport/node_names.hpp"
#include "transport/refusal_log.hpp"
#include "transport/refusal_reason.hpp"
#include "transport/run_membership.hpp"
#include "transport/station_authority.hpp"

namespace dofc::transport {

/// The publishing node of a cycle-topic sample: the plant for sensor samples, the pair of the
/// sample's station for measurements and commands.
inline std::string SenderOf(const dofc_wire_SensorSample&) { return kPlantNode; }
inline std::string SenderOf(const dofc_wire_Measurement& m) { return PairNodeName(m.station); }
inline std::string SenderOf(const dofc_wire_Command& c) { return PairNodeName(c.station); }

/// A Reader<T> of a cycle topic (SensorSample, Measurement, Command) with the fault injector
/// between DDS and the node logic, on the receiving side. Every sample taken from DDS is
/// offered to its link's LinkInjector, which drops, delays, duplicates or reorders it; Take
/// returns the samples due now, in release order. With a null or empty injector samples pass
/// straight through (one branch per sample).
///
/// It also records, per station, the newest step that *arrived* (whatever the injector then
/// did with it): a lockstep node waits on arrivals, not deliveries, so that it knows nothing is
/// still in flight before it decides with what was delivered.
/// Not thread-safe; the cycle path never throws except std::bad_alloc (reserve to avoid it).
template <class T>
class InjectingReader {
 public:
  /// The receiver's clock for releases: `cycle` its loop step (lockstep), `now_ns` CLOCK_MONOTONIC
  /// (realtime).
  struct Now {
    int64_t cycle = 0;
    int64_t now_ns = 0;
  };

  /// @param injector may be null (no faults); must outlive the reader.
  /// @param reliability what the reader asks of the (reliable) writers (topics.hpp).
  /// @param partitions subscribe only there (Reader<T>); empty: the topic's default.
  /// @throws TransportError as Reader<T>.
  InjectingReader(Participant& participant, FaultInjector* injector,
                  CycleReliability reliability = CycleReliability::kReliable,
                  const std::vector<std::string>& partitions = {})
      : reader_(participant, WireTopic<T>::kName, WireTopic<T>::descriptor(),
                WireTopic<T>::DefaultQos(), ReaderQos(reliability), partitions),
        injector_(injector != nullptr && !injector->empty() ? injector : nullptr),
        lockstep_(injector == nullptr || injector->plan().clock == FaultPlan::Clock::kLockstep) {
    raw_.reserve(detail::kTakeBatch);
    held_.reserve(256);
  }

  /// Takes what DDS has (up to `max`) and offers each sample to its link's injector (which
  /// drops it or schedules its delivery); arrivals are recorded either way. Returns the number
  /// of samples taken from DDS.
  size_t Pull(size_t max) {
    if (membership_ != nullptr || authority_ != nullptr || check_) {
      // Only samples of the run's own writers (RunMembership), only commands whose writer may
      // command the station they name (StationAuthority), and only samples the validator
      // accepts; the others are counted and never arrive.
      reader_.TakeWithInfo(raw_info_, max);
      raw_.clear();
      for (const auto& [sample, info] : raw_info_) {
        if (!info.valid_data) continue;
        if (only_station_ != 0 && sample.station != only_station_) continue;
        RefusalReason why = RefusalReason::kAccepted;
        if (membership_ != nullptr) why = membership_->Check(info.publication_handle);
        if (why == RefusalReason::kAccepted && authority_ != nullptr) {
          why = authority_->Check(info.publication_handle, sample.station);
        }
        if (why == RefusalReason::kAccepted && check_) {
          why = check_(sample, info.publication_handle);
        }
        if (why == RefusalReason::kAccepted) {
          raw_.push_back(sample);
        } else if (log_ != nullptr) {
          log_->Count(reader_.topic_name(), why, reader_.handle(), info.publication_handle);
        }
      }
    } else {
      reader_.Take(raw_, max);
    }
    const int64_t arrival_ns = injector_ != nullptr ? NowMonotonicNs() : 0;
    for (const T& s : raw_) {
      if (only_station_ != 0 && s.station != only_station_) continue;
      NoteArrival(s.station, s.step);
      if (injector_ == nullptr) {
        held_.push_back({s.step, arrival_ns, next_seq_++, s});
        continue;
      }
      LinkInjector& link = LinkOf(s);
      const Verdict v = link.Decide(s.step, arrival_ns);
      if (v.drop) continue;
      for (int c = 0; c < v.copies; ++c) {
        held_.push_back({v.release_cycle, v.release_ns, next_seq_++, s});
      }
    }
    return raw_.size();
  }

  /// Replaces `out` with the pulled samples whose delivery is due at `now`, in (release time,
  /// arrival) order, and forgets them. Returns out.size(). Without an injector every pulled
  /// sample is due.
  size_t Release(std::vector<T>& out, Now now) {
    out.clear();
    if (injector_ == nullptr) {
      for (const Held& h : held_) out.push_back(h.value);
      held_.clear();
      return out.size();
    }
    auto due = [&](const Held& h) {
      return lockstep_ ? h.release_cycle <= now.cycle : h.release_ns <= now.now_ns;
    };
    auto first_not_due = std::stable_partition(held_.begin(), held_.end(), due);
    std::sort(held_.begin(), first_not_due, [&](const Held& a, const Held& b) {
      const int64_t ka = lockstep_ ? a.release_cycle : a.release_ns;
      const int64_t kb = lockstep_ ? b.release_cycle : b.release_ns;
      return ka != kb ? ka < kb : a.seq < b.seq;
    });
    for (auto it = held_.begin(); it != first_not_due; ++it) out.push_back(it->value);
    held_.erase(held_.begin(), first_not_due);
    return out.size();
  }

  /// Pull then Release.
  size_t Take(std::vector<T>& out, size_t max, Now now) {
    Pull(max);
    return Release(out, now);
  }

  /// Accept a sample only if its writer's partition entitles it to the station the sample
  /// names (StationAuthority; for dofc/command). Refusals are counted in authority().
  void RequireStationAuthority(const std::string& run_partition, bool allow_any_station) {
    authority_ =
        std::make_unique<StationAuthority>(reader_.handle(), run_partition, allow_any_station);
    raw_info_.reserve(detail::kTakeBatch);
  }
  /// Accept a sample only from a writer that carries the run's key `run_key` in its USER_DATA
  /// (RunMembership), checked before everything else; refusals (kNotOfThisRun, kUnknownWriter)
  /// are counted in the Validate log. Empty `run_key`: no check.
  void RequireRunMembership(const std::string& run_key) {
    if (run_key.empty()) {
      membership_.reset();
      return;
    }
    membership_ =
        std::make_unique<RunMembership>(RunMembership::ForReader(reader_.handle(), run_key));
    raw_info_.reserve(detail::kTakeBatch);
  }
  /// The run-membership check, or null if not required.
  const RunMembership* membership() const { return membership_.get(); }
  /// Validates every sample before it arrives: `check(sample, writer)` (a CommandValidator,
  /// MeasurementValidator or SensorValidator bound to the node's state) returns kAccepted or the
  /// reason of a refusal, which is counted in `log` (may be null; must outlive the reader) under
  /// this reader's topic and the writer. A refused sample is not recorded as arrived, so a
  /// forged step cannot advance a lockstep node. `check` must not throw.
  void Validate(std::function<RefusalReason(const T&, dds_instance_handle_t)> check,
                RefusalLog* log) {
    check_ = std::move(check);
    log_ = log;
    raw_info_.reserve(detail::kTakeBatch);
  }

  /// The authority check, or null if not required.
  const StationAuthority* authority() const { return authority_.get(); }

  /// Keep only samples of `station` (0: all): the others are discarded before injection and
  /// arrival bookkeeping (a pair reads the sensor topic for its own station alone).
  void OnlyStation(uint32_t station) { only_station_ = station; }

  /// The newest step that arrived from DDS for `station` (-1: none yet).
  int64_t ArrivedStep(uint32_t station) const {
    for (const auto& [st, step] : arrived_) {
      if (st == station) return step;
    }
    return -1;
  }

  /// Realtime: the earliest pending release [CLOCK_MONOTONIC ns], or INT64_MAX if none (always
  /// in lockstep); a node bounds its wait by it.
  int64_t NextReleaseNs() const {
    int64_t t = std::numeric_limits<int64_t>::max();
    if (injector_ == nullptr) return held_.empty() ? t : 0;
    if (lockstep_) return t;  // lockstep releases follow the receiver's step, not the clock
    for (const Held& h : held_) t = std::min(t, h.release_ns);
    return t;
  }
  size_t pending() const { return held_.size(); }

  /// The injector (null: samples pass straight through).
  const FaultInjector* injector() const { return injector_; }
  Reader<T>& reader() { return reader_; }
  dds_entity_t handle() const { return reader_.handle(); }

 private:
  struct Held {
    int64_t release_cycle;
    int64_t release_ns;
    uint64_t seq;
    T value;
  };

  // WireTopic<T>'s QoS with kCycleReaderHistoryDepth per key.
  static Qos ReaderQos(CycleReliability reliability) {
    Qos q = WireTopic<T>::DefaultQos();
    dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, kCycleReaderHistoryDepth);
    if (reliability == CycleReliability::kBestEffort) {
      dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
    }
    return q;
  }

  void NoteArrival(uint32_t station, int64_t step) {
    for (auto& [st, s] : arrived_) {
      if (st == station) {
        s = std::max(s, step);
        return;
      }
    }
    arrived_.emplace_back(station, step);
  }

  LinkInjector& LinkOf(const T& s) {
    for (const auto& [st, link] : links_) {
      if (st == s.station) return *link;
    }
    LinkInjector& link = injector_->Link(reader_.topic_name(), SenderOf(s), s.station);
    links_.emplace_back(s.station, &link);
    return link;
  }

  Reader<T> reader_;
  FaultInjector* injector_;
  bool lockstep_;
  uint32_t only_station_ = 0;
  std::vector<T> raw_;
  std::vector<std::pair<T, dds_sample_info_t>> raw_info_;
  std::unique_ptr<RunMembership> membership_;
  std::unique_ptr<StationAuthority> authority_;
  std::function<RefusalReason(const T&, dds_instance_handle_t)> check_;
  RefusalLog* log_ = nullptr;
  std::vector<Held> held_;
  uint64_t next_seq_ = 0;
  std::vector<std::pair<uint32_t, int64_t>> arrived_;
  std::vector<std::pair<uint32_t, LinkInjector*>> links_;
};

}  // namespace dofc::transport
