#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace dofc::nodes {

/// The realtime plant's schedule: step k is due at anchor + k * period (CLOCK_MONOTONIC [ns]),
/// and its commands until anchor + (k + deadline_fraction) * period. What happens once a step
/// starts a whole period late (an overrun: the plant stalled, or its work did not fit):
/// - kCatchUp: the anchor stays; the plant runs its steps back to back until it is on time
///   again. Meanwhile every deadline has already passed when the step's samples go out, so the
///   pairs get no window: their commands count as late, the held ones act.
/// - kReAnchor: the anchor moves so that the overrun step is due now; the time skipped is
///   counted (slips, slipped_ns). Simulated time then trails wall time by the total slip, and
///   the steps after it get their whole command window again.
/// Either way the overrun itself is counted (overruns), and so is every step begun after its
/// command deadline (after_deadline): a late step is never hidden. Pure arithmetic on the
/// times it is given, so that it is tested without a clock.
class StepSchedule {
 public:
  enum class Policy { kCatchUp, kReAnchor };

  StepSchedule(int64_t anchor_ns, int64_t period_ns, double deadline_fraction, Policy policy);

  /// Step k starts at `now_ns`: counts it, re-anchors on an overrun if the policy says so, and
  /// returns the time step k is due (the plant sleeps until then; in the past if behind).
  int64_t Begin(int64_t k, int64_t now_ns);
  /// Step k's due time and its command deadline under the anchor in force.
  int64_t Due(int64_t k) const { return anchor_ns_ + k * period_ns_; }
  int64_t Deadline(int64_t k) const;

  Policy policy() const { return policy_; }
  /// Steps begun more than a whole period after their due time (before any re-anchoring).
  int64_t overruns() const { return overruns_; }
  /// Steps begun after their command deadline (overruns included).
  int64_t after_deadline() const { return after_deadline_; }
  int64_t slips() const { return slips_; }                  ///< Re-anchorings (kReAnchor only).
  int64_t slipped_ns() const { return slipped_ns_; }        ///< Time they skipped, summed [ns].
  int64_t max_behind_ns() const { return max_behind_ns_; }  ///< Latest start seen [ns].

 private:
  int64_t anchor_ns_;
  int64_t period_ns_;
  int64_t deadline_offset_ns_;
  Policy policy_;
  int64_t overruns_ = 0, after_deadline_ = 0, slips_ = 0, slipped_ns_ = 0, max_behind_ns_ = 0;
};

/// "catch-up" | "re-anchor".
const char* SchedulePolicyName(StepSchedule::Policy p);
/// The policy of a name SchedulePolicyName gives; nullopt for anything else.
std::optional<StepSchedule::Policy> ParseSchedulePolicy(const std::string& name);

}  // namespace dofc::nodes
