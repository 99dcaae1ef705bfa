#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "transport/fault_plan.hpp"

namespace dofc::transport {

/// What happens to one received sample on one link.
struct Verdict {
  bool drop = false;
  int copies = 1;              ///< 2 when duplicated.
  int64_t release_cycle = 0;   ///< Lockstep: deliver when the receiver's step reaches this.
  int64_t release_ns = 0;      ///< Realtime: deliver at this CLOCK_MONOTONIC time [ns].
};

/// Counts of one link (publisher -> this node, one topic). Injected events are counted apart
/// from `gaps`: steps that never arrived at all (lost inside DDS or the network, or superseded
/// in a keep-last history before this node took them).
struct LinkCounters {
  uint64_t received = 0;           ///< Samples that reached the injector.
  uint64_t dropped_loss = 0;       ///< Bernoulli loss.
  uint64_t dropped_burst = 0;      ///< Gilbert–Elliott loss.
  uint64_t dropped_partition = 0;  ///< Partition outage.
  uint64_t delayed = 0;            ///< Delivered with a delay > 0.
  uint64_t duplicated = 0;
  uint64_t reordered = 0;
  uint64_t gaps = 0;               ///< Steps missing in the arrivals (not injected).
  uint64_t drop_runs = 0;          ///< Runs of consecutive injected drops ...
  uint64_t drop_run_samples = 0;   ///< ... their total length ...
  uint64_t max_drop_run = 0;       ///< ... and the longest.
  double delay_sum_ms = 0.0;       ///< Over delivered samples.
  double max_delay_ms = 0.0;
  uint64_t dropped() const { return dropped_loss + dropped_burst + dropped_partition; }
};

/// The faults on one link: the rules and partitions that select it, their random streams (one
/// per link, seeded from the plan's seed and the link's names, so a link's draws do not depend
/// on how samples of other links interleave) and the Gilbert–Elliott states.
class LinkInjector {
 public:
  /// `key`: the sample key (station) the link carries; several keys from one publisher (the
  /// plant's sensor samples) get separate streams.
  LinkInjector(const FaultPlan& plan, std::string from, std::string to, std::string topic,
               uint32_t key);

  /// True if some rule or partition selects this link (else Decide always delivers at once).
  bool active() const { return !rules_.empty() || !partitions_.empty(); }

  /// Decides the fate of the sample of loop step `step` that arrived at `arrival_ns`
  /// (CLOCK_MONOTONIC). Samples of one link must be offered in arrival order. Never throws.
  Verdict Decide(int64_t step, int64_t arrival_ns) noexcept;

  const LinkCounters& counters() const { return counters_; }
  const std::string& from() const { return from_; }
  const std::string& to() const { return to_; }
  const std::string& topic() const { return topic_; }
  uint32_t key() const { return key_; }

 private:
  double Uniform() noexcept;
  void NoteDrop(bool dropped) noexcept;

  const FaultPlan* plan_;
  std::string from_, to_, topic_;
  uint32_t key_;
  std::vector<const LinkRule*> rules_;
  std::vector<bool> bad_state_;  // Per rule: Gilbert–Elliott state.
  std::vector<const PartitionSpec*> partitions_;
  std::vector<bool> from_inside_, to_inside_;
  uint64_t rng_state_ = 0;
  int64_t last_step_ = -1;
  uint64_t current_run_ = 0;
  LinkCounters counters_;
};

/// Longest delay the injector applies [ms] (a larger draw is clamped): longer than any run.
inline constexpr double kMaxInjectedDelayMs = 1e9;

/// The fault injector of one receiving node: one LinkInjector per (topic, publisher), created
/// on first use. Not thread-safe (one per node, used from its loop thread).
class FaultInjector {
 public:
  /// @param plan validated (ValidateFaultPlan); `self` this node's name ("plant", "sa-3").
  FaultInjector(FaultPlan plan, std::string self);

  /// The link from `from` on `topic` carrying key `key` to this node; stable address for the
  /// injector's life.
  LinkInjector& Link(const std::string& topic, const std::string& from, uint32_t key);

  const FaultPlan& plan() const { return plan_; }
  const std::string& self() const { return self_; }
  bool empty() const { return plan_.empty(); }

  /// {"links": [{from, to, topic, received, dropped{loss,burst,partition}, delayed, ...}],
  ///  "totals": {...}} over every link seen so far.
  nlohmann::json CountersJson() const;

 private:
  FaultPlan plan_;
  std::string self_;
  std::map<std::tuple<std::string, std::string, uint32_t>, std::unique_ptr<LinkInjector>> links_;
};

}  // namespace dofc::transport
