#include "transport/fault_injector.hpp"

#include <algorithm>
#include <cmath>

namespace dofc::transport {
namespace {

// FNV-1a over the link's names, mixed with the seed by SplitMix64: a link's random stream.
uint64_t LinkSeed(uint64_t seed, const std::string& from, const std::string& to,
                  const std::string& topic, uint32_t key) {
  uint64_t h = 1469598103934665603ull;
  for (const std::string* s : {&from, &to, &topic}) {
    for (const char c : *s) {
      h ^= static_cast<uint8_t>(c);
      h *= 1099511628211ull;
    }
    h ^= 0xff;
    h *= 1099511628211ull;
  }
  h ^= key;
  h *= 1099511628211ull;
  return seed ^ h;
}

bool Selects(const std::string& selector, const std::string& name) {
  return selector.empty() || selector == name;
}

bool Contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

constexpr double kPi = 3.14159265358979323846;

}  // namespace

LinkInjector::LinkInjector(const FaultPlan& plan, std::string from, std::string to,
                           std::string topic, uint32_t key)
    : plan_(&plan),
      from_(std::move(from)),
      to_(std::move(to)),
      topic_(std::move(topic)),
      key_(key) {
  for (const LinkRule& r : plan.rules) {
    if (Selects(r.from, from_) && Selects(r.to, to_) && Selects(r.topic, topic_)) {
      rules_.push_back(&r);
    }
  }
  bad_state_.assign(rules_.size(), false);
  for (const PartitionSpec& p : plan.partitions) {
    const bool a = Contains(p.nodes, from_);
    const bool b = Contains(p.nodes, to_);
    if (a != b) partitions_.push_back(&p);  // Only links that cross the cut.
  }
  rng_state_ = LinkSeed(plan.seed, from_, to_, topic_, key_);
}

double LinkInjector::Uniform() noexcept {
  // SplitMix64; 53 random bits -> [0, 1).
  uint64_t z = (rng_state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

void LinkInjector::NoteDrop(bool dropped) noexcept {
  if (dropped) {
    ++current_run_;
    return;
  }
  if (current_run_ > 0) {
    ++counters_.drop_runs;
    counters_.drop_run_samples += current_run_;
    counters_.max_drop_run = std::max(counters_.max_drop_run, current_run_);
    current_run_ = 0;
  }
}

Verdict LinkInjector::Decide(int64_t step, int64_t arrival_ns) noexcept {
  ++counters_.received;
  if (last_step_ >= 0 && step > last_step_ + 1) {
    counters_.gaps += static_cast<uint64_t>(step - last_step_ - 1);
  }
  last_step_ = std::max(last_step_, step);
  Verdict v;
  v.release_cycle = step;
  v.release_ns = arrival_ns;
  if (!active()) return v;
  const double t = static_cast<double>(step) * plan_->period_s;  // run time of the sample
  for (const PartitionSpec* p : partitions_) {
    if (t >= p->start_s && t < p->end_s) {
      ++counters_.dropped_partition;
      v.drop = true;
    }
  }
  double delay_ms = 0.0;
  bool burst_drop = false, loss_drop = false, reorder = false;
  for (size_t i = 0; i < rules_.size(); ++i) {
    const LinkRule& r = *rules_[i];
    // A fixed number of draws per rule and sample, whatever the outcome, so that a link's
    // stream stays aligned with its steps.
    const double u_loss = Uniform(), u_ge_loss = Uniform(), u_ge_move = Uniform();
    const double u_j1 = Uniform(), u_j2 = Uniform(), u_dup = Uniform(), u_re = Uniform();
    if (!(t >= r.start_s && t < r.end_s)) continue;
    if (u_loss < r.loss) loss_drop = true;
    if (r.burst.enabled) {
      const bool bad = bad_state_[i];
      if (u_ge_loss < (bad ? r.burst.loss_bad : r.burst.loss_good)) burst_drop = true;
      bad_state_[i] = bad ? !(u_ge_move < r.burst.p_bad_to_good)
                          : (u_ge_move < r.burst.p_good_to_bad);
    }
    double extra = 0.0;
    switch (r.jitter.kind) {
      case JitterSpec::Kind::kNone: break;
      case JitterSpec::Kind::kUniform: extra = u_j1 * r.jitter.scale_ms; break;
      case JitterSpec::Kind::kNormal:
        extra = r.jitter.scale_ms * std::sqrt(-2.0 * std::log1p(-u_j1)) *
                std::cos(2.0 * kPi * u_j2);
        break;
      case JitterSpec::Kind::kShiftedExponential:
        extra = -r.jitter.scale_ms * std::log1p(-u_j1);
        break;
      case JitterSpec::Kind::kPareto:
        extra = r.jitter.scale_ms * (std::pow(1.0 - u_j1, -1.0 / r.jitter.shape) - 1.0);
        break;
    }
    delay_ms += std::max(0.0, r.delay_ms + extra);
    if (u_dup < r.duplicate) v.copies = 2;
    if (u_re < r.reorder) reorder = true;
  }
  if (!v.drop && burst_drop) {
    ++counters_.dropped_burst;
    v.drop = true;
  }
  if (!v.drop && loss_drop) {
    ++counters_.dropped_loss;
    v.drop = true;
  }
  NoteDrop(v.drop);
  if (v.drop) return v;
  if (reorder) {
    ++counters_.reordered;
    delay_ms += plan_->period_s * 1e3;  // one period more: the next sample overtakes it
  }
  if (v.copies == 2) ++counters_.duplicated;
  if (delay_ms > 0.0) {
    ++counters_.delayed;
    counters_.delay_sum_ms += delay_ms;
    counters_.max_delay_ms = std::max(counters_.max_delay_ms, delay_ms);
  }
  // A heavy-tailed draw (Pareto) can exceed any clock: past 1e9 ms (11.6 days, longer than any
  // run: at most 1e7 steps) the sample is simply never delivered within the run, and the
  // conversions below stay within int64.
  delay_ms = std::min(delay_ms, kMaxInjectedDelayMs);
  const double periods = delay_ms * 1e-3 / plan_->period_s;
  v.release_cycle = step + static_cast<int64_t>(std::ceil(periods - 1e-9));
  v.release_ns = arrival_ns + static_cast<int64_t>(std::llround(delay_ms * 1e6));
  return v;
}

FaultInjector::FaultInjector(FaultPlan plan, std::string self)
    : plan_(std::move(plan)), self_(std::move(self)) {}

LinkInjector& FaultInjector::Link(const std::string& topic, const std::string& from,
                                  uint32_t key) {
  auto& slot = links_[{topic, from, key}];
  if (!slot) slot = std::make_unique<LinkInjector>(plan_, from, self_, topic, key);
  return *slot;
}

nlohmann::json FaultInjector::CountersJson() const {
  using nlohmann::json;
  json links = json::array();
  LinkCounters total;
  for (const auto& [key, link] : links_) {
    const LinkCounters& c = link->counters();
    const uint64_t delivered = c.received - c.dropped();
    links.push_back(
        {{"from", link->from()},
         {"to", link->to()},
         {"topic", link->topic()},
         {"station", link->key()},
         {"received", c.received},
         {"injected_dropped",
          {{"loss", c.dropped_loss},
           {"burst", c.dropped_burst},
           {"partition", c.dropped_partition},
           {"total", c.dropped()}}},
         {"delayed", c.delayed},
         {"duplicated", c.duplicated},
         {"reordered", c.reordered},
         {"not_arrived", c.gaps},
         {"drop_runs",
          {{"count", c.drop_runs},
           {"mean_length", c.drop_runs > 0 ? static_cast<double>(c.drop_run_samples) /
                                                 static_cast<double>(c.drop_runs)
                                           : 0.0},
           {"max_length", c.max_drop_run}}},
         {"delay_ms",
          {{"mean", delivered > 0 ? c.delay_sum_ms / static_cast<double>(delivered) : 0.0},
           {"max", c.max_delay_ms}}}});
    total.received += c.received;
    total.dropped_loss += c.dropped_loss;
    total.dropped_burst += c.dropped_burst;
    total.dropped_partition += c.dropped_partition;
    total.delayed += c.delayed;
    total.duplicated += c.duplicated;
    total.reordered += c.reordered;
    total.gaps += c.gaps;
  }
  return {{"links", links},
          {"totals",
           {{"received", total.received},
            {"injected_dropped", total.dropped()},
            {"delayed", total.delayed},
            {"duplicated", total.duplicated},
            {"reordered", total.reordered},
            {"not_arrived", total.gaps}}}};
}

}  // namespace dofc::transport
