#include "testbed/pair_controller.hpp"

#include <algorithm>

namespace dofc::nodes {

PairController::PairController(uint32_t station, int max_age_steps, bool lockstep)
    : me_(station), max_age_steps_(max_age_steps), lockstep_(lockstep) {
  latest_.reserve(64);
  age_hist_.reserve(static_cast<size_t>(std::max(max_age_steps, 0)) + 1);
  Slot(me_);
}

void PairController::SetRow(Row row) {
  row_ = std::move(row);
  for (uint32_t j : row_.stations) Slot(j);  // the table's slots exist before the cycle
}

PairController::Latest& PairController::Slot(uint32_t station) {
  for (Latest& l : latest_) {
    if (l.station == station) return l;
  }
  latest_.push_back({station});
  return latest_.back();
}

const PairController::Latest& PairController::Of(uint32_t station) const noexcept {
  static const Latest kNone{};
  for (const Latest& l : latest_) {
    if (l.station == station) return l;
  }
  return kNone;
}

void PairController::OwnSample(int64_t step, double rate, double displacement) noexcept {
  Latest& l = latest_.front();  // Slot(me_) was created first
  if (step > l.data_step) {
    l.cycle = step;
    l.data_step = step;
    l.rate = rate;
    l.disp = displacement;
  }
}

void PairController::PeerMeasurement(const dofc_wire_Measurement& m) noexcept {
  if (m.station == me_) return;
  for (Latest& l : latest_) {
    if (l.station != m.station) continue;
    if (m.step > l.cycle) {
      l.cycle = m.step;
      l.data_step = m.sample_step;
      l.rate = m.rate;
      l.disp = m.displacement;
    }
    return;
  }
  // A station not (yet) in the row: kept, so that an epoch switch finds its data.
  latest_.push_back({m.station, m.step, m.sample_step, m.rate, m.displacement});
}

void PairController::BeginCycle(int64_t c) noexcept {
  cycle_ = c;
  if (lockstep_) latest_.front().cycle = c;
}

dofc_wire_Measurement PairController::Measurement() noexcept {
  const Latest& mine = latest_.front();
  dofc_wire_Measurement m{};
  m.station = me_;
  m.step = cycle_;
  m.sample_step = mine.data_step;
  m.rate = mine.rate;
  m.displacement = mine.disp;
  if (!active()) {
    ++silent_;
    last_cycle_ = cycle_;
    cycle_ = -1;
  }
  return m;
}

dofc_wire_Command PairController::Answer() noexcept {
  double rate_sum = 0.0;
  double disp_sum = 0.0;
  uint32_t used = 0;
  int64_t oldest = -1;
  for (size_t j = 0; j < row_.stations.size(); ++j) {
    if (!Needed(j)) continue;
    const Latest& l = Of(row_.stations[j]);
    if (l.data_step < 0 || cycle_ - l.data_step > max_age_steps_) {
      ++dropped_;
      continue;
    }
    if (l.cycle == cycle_) {
      ++fresh_;
    } else {
      ++held_;
    }
    // Realtime: a peer's data may be a step newer than our own sample (age 0 then).
    const auto age = static_cast<size_t>(std::max<int64_t>(0, cycle_ - l.data_step));
    if (age_hist_.size() <= age) age_hist_.resize(age + 1, 0);
    ++age_hist_[age];
    rate_sum += row_.rate[j] * l.rate;
    disp_sum += row_.disp[j] * l.disp;
    oldest = oldest < 0 ? l.data_step : std::min(oldest, l.data_step);
    ++used;
  }
  dofc_wire_Command c{};
  c.station = me_;
  c.step = cycle_;
  c.sample_step = oldest;
  c.epoch = row_.epoch;
  c.terms_used = used;
  c.force = -(rate_sum + disp_sum);
  ++commands_;
  last_cycle_ = cycle_;
  cycle_ = -1;
  return c;
}

std::vector<uint32_t> PairController::NeededPeers() const {
  std::vector<uint32_t> peers;
  for (size_t t = 0; t < row_.stations.size(); ++t) {
    if (row_.stations[t] != me_ && Needed(t)) peers.push_back(row_.stations[t]);
  }
  return peers;
}

PairCountsSummary PairController::Counts() const {
  return {.commands = commands_,
          .silent_cycles = silent_,
          .terms = {.fresh = fresh_, .held = held_, .left_out = dropped_},
          .term_age_steps_histogram = age_hist_,
          .max_age_steps = max_age_steps_,
          .epoch = row_.epoch};
}

}  // namespace dofc::nodes
