#include "testbed/command_collector.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <set>
#include <stdexcept>

namespace dofc::nodes {

CommandCollector::CommandCollector(Options options)
    : o_(std::move(options)), stations_(o_.stations) {
  if (stations_.empty()) throw std::invalid_argument("CommandCollector: no stations");
  if (std::set<int>(stations_.begin(), stations_.end()).size() != stations_.size()) {
    throw std::invalid_argument("CommandCollector: a station is listed twice");
  }
  if (o_.max_age_steps < 0) {
    throw std::invalid_argument(
        fmt::format("CommandCollector: max_age_steps is {}, expected >= 0", o_.max_age_steps));
  }
  latest_.resize(stations_.size());
  have_.assign(stations_.size(), 0);
  zeroed_.assign(stations_.size(), 0);
  times_.resize(static_cast<size_t>(kSampleHistory));
  age_hist_.reserve(static_cast<size_t>(o_.max_age_steps) + 1);
  events_.reserve(64);
}

int CommandCollector::IndexOf(uint32_t station) const noexcept {
  for (size_t i = 0; i < stations_.size(); ++i) {
    if (static_cast<uint32_t>(stations_[i]) == station) return static_cast<int>(i);
  }
  return -1;
}

void CommandCollector::BeginStep(int64_t k, int64_t sample_mono_ns) noexcept {
  k_ = k;
  closed_ = false;
  times_[static_cast<size_t>(k % kSampleHistory)] = {k, sample_mono_ns};
  std::fill(have_.begin(), have_.end(), 0);
}

void CommandCollector::Deliver(const dofc_wire_Command& c, int64_t recv_mono_ns) noexcept {
  const int i = IndexOf(c.station);
  if (i < 0) return;
  const auto si = static_cast<size_t>(i);
  Latest& l = latest_[si];
  if (c.step <= l.step) {  // a duplicate, or overtaken by a newer command (never applied)
    if (c.step < l.step) ++untimed_;
    return;
  }
  if (c.step < k_ && o_.realtime) ++stale_;
  l = {c.step, c.sample_step, recv_mono_ns, c.epoch, c.force};
  if (c.step == k_) have_[si] = 1;
  // Timed against its own step's sensor publication, on time or not.
  const StepTimes& t = times_[static_cast<size_t>(((c.step % kSampleHistory) + kSampleHistory) %
                                                  kSampleHistory)];
  if (c.step < 0 || t.step != c.step) {
    ++untimed_;
    return;
  }
  const int64_t lat = recv_mono_ns - t.sample_mono;
  latency_.Add(lat);
  if (o_.realtime && (c.step < k_ || closed_)) late_latency_.Add(lat);
}

bool CommandCollector::Complete(std::span<const int64_t> arrived_step) const noexcept {
  for (size_t i = 0; i < stations_.size(); ++i) {
    if (o_.realtime ? !have_[i] : (!zeroed_[i] && arrived_step[i] < k_)) return false;
  }
  return true;
}

uint32_t CommandCollector::Apply(int64_t now_mono_ns, std::span<const int64_t> arrived_step,
                                 Eigen::VectorXd& u) {
  closed_ = true;
  bool all_epoch = true;
  uint32_t epoch_k = 0;
  for (size_t si = 0; si < stations_.size(); ++si) {
    const auto i = static_cast<Eigen::Index>(si);
    const Latest& l = latest_[si];
    if (o_.realtime && !have_[si]) ++late_;
    // The watchdog judges the pair: lockstep, its command of step k did not even arrive in
    // time; realtime, nothing was delivered for watchdog_ns.
    const bool silent = o_.realtime ? (l.step < 0 || now_mono_ns - l.recv_mono > o_.watchdog_ns)
                                    : arrived_step[si] < k_;
    if (silent && !zeroed_[si] && l.step >= 0) {
      zeroed_[si] = 1;
      events_.push_back({k_, stations_[si], "watchdog_zero"});
    } else if (!silent && zeroed_[si]) {
      zeroed_[si] = 0;
      events_.push_back({k_, stations_[si], "command_resumed"});
    }
    bool usable = !silent && l.step >= 0 && l.sample_step >= 0;
    if (usable && k_ - l.sample_step > o_.max_age_steps) {
      usable = false;  // data-age discipline
      ++too_old_;
    }
    if (!usable) {
      u(i) = 0.0;
      ++missing_;
      continue;
    }
    if (o_.realtime && !have_[si]) ++held_;
    u(i) = l.force;
    const auto age = static_cast<size_t>(std::max<int64_t>(0, k_ - l.sample_step));
    if (age_hist_.size() <= age) age_hist_.resize(age + 1, 0);
    ++age_hist_[age];
    if (epoch_k == 0) epoch_k = l.epoch;
    if (l.epoch != epoch_k) all_epoch = false;
    epochs_.try_emplace(l.epoch, k_, -1);
  }
  if (epoch_k != 0 && all_epoch) {
    auto& e = epochs_[epoch_k];
    if (e.second < 0) e.second = k_;
  }
  return epoch_k;
}

CommandCountsSummary CommandCollector::Summary() const {
  CommandCountsSummary s;
  s.latency_us = latency_.SummaryUs();
  s.late_latency_us = late_latency_.SummaryUs();
  s.latency_histogram_us = latency_.BinsUs();
  s.late = late_;
  s.missing = missing_;
  s.held = held_;
  s.stale = stale_;
  s.too_old = too_old_;
  s.untimed_commands = untimed_;
  s.command_age_steps_histogram = age_hist_;
  for (const auto& [e, ks] : epochs_) {
    s.epochs.push_back(
        {.epoch = e,
         .first_step = ks.first,
         .all_pairs_step = ks.second >= 0 ? std::optional<int64_t>(ks.second) : std::nullopt});
  }
  for (const Event& e : events_) {
    s.events.push_back({.step = e.step, .station = e.station, .event = e.what});
  }
  return s;
}

}  // namespace dofc::nodes
