#include "testbed/step_schedule.hpp"

#include <algorithm>

namespace dofc::nodes {

StepSchedule::StepSchedule(int64_t anchor_ns, int64_t period_ns, double deadline_fraction,
                           Policy policy)
    : anchor_ns_(anchor_ns),
      period_ns_(period_ns),
      deadline_offset_ns_(static_cast<int64_t>(deadline_fraction * static_cast<double>(period_ns))),
      policy_(policy) {}

int64_t StepSchedule::Deadline(int64_t k) const { return Due(k) + deadline_offset_ns_; }

int64_t StepSchedule::Begin(int64_t k, int64_t now_ns) {
  const int64_t behind = now_ns - Due(k);
  max_behind_ns_ = std::max(max_behind_ns_, behind);
  if (now_ns > Deadline(k)) ++after_deadline_;
  if (behind > period_ns_) {  // a whole period behind
    ++overruns_;
    if (policy_ == Policy::kReAnchor) {
      anchor_ns_ += behind;  // step k is due now
      ++slips_;
      slipped_ns_ += behind;
    }
  }
  return Due(k);
}

const char* SchedulePolicyName(StepSchedule::Policy p) {
  return p == StepSchedule::Policy::kReAnchor ? "re-anchor" : "catch-up";
}

std::optional<StepSchedule::Policy> ParseSchedulePolicy(const std::string& name) {
  if (name == "catch-up") return StepSchedule::Policy::kCatchUp;
  if (name == "re-anchor") return StepSchedule::Policy::kReAnchor;
  return std::nullopt;
}

}  // namespace dofc::nodes
