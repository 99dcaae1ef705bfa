#include "runtime/latency_histogram.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace dofc::runtime {
namespace {

constexpr int64_t kSub = int64_t{1} << LatencyHistogram::kSubBits;
constexpr int64_t kTop = (int64_t{1} << LatencyHistogram::kMaxBits) - 1;

}  // namespace

int LatencyHistogram::BucketOf(int64_t ns) noexcept {
  const int64_t v = std::clamp<int64_t>(ns, 0, kTop);
  if (v < kSub) return static_cast<int>(v);  // exact below 256 ns
  // v in [2^e, 2^(e+1)), e >= kSubBits: kSub linear sub-buckets of width 2^(e - kSubBits).
  const int e = 63 - std::countl_zero(static_cast<uint64_t>(v));
  const int shift = e - kSubBits;
  const auto sub = static_cast<int>((v >> shift) - kSub);
  return ((shift + 1) << kSubBits) + sub;
}

int64_t LatencyHistogram::BucketLow(int b) noexcept {
  if (b < kSub) return b;
  const int shift = (b >> kSubBits) - 1;
  const int64_t sub = b & (kSub - 1);
  return (kSub + sub) << shift;
}

int64_t LatencyHistogram::BucketHigh(int b) noexcept {
  if (b < kSub) return b + 1;
  const int shift = (b >> kSubBits) - 1;
  return BucketLow(b) + (int64_t{1} << shift);
}

void LatencyHistogram::Add(int64_t ns) noexcept {
  const int64_t v = std::clamp<int64_t>(ns, 0, kTop);
  ++counts_[static_cast<size_t>(BucketOf(v))];
  if (count_ == 0) {
    min_ns_ = max_ns_ = v;
  } else {
    min_ns_ = std::min(min_ns_, v);
    max_ns_ = std::max(max_ns_, v);
  }
  ++count_;
  sum_ns_ += v;
}

void LatencyHistogram::Merge(const LatencyHistogram& other) noexcept {
  if (other.count_ == 0) return;
  for (size_t b = 0; b < counts_.size(); ++b) counts_[b] += other.counts_[b];
  min_ns_ = count_ ? std::min(min_ns_, other.min_ns_) : other.min_ns_;
  max_ns_ = count_ ? std::max(max_ns_, other.max_ns_) : other.max_ns_;
  count_ += other.count_;
  sum_ns_ += other.sum_ns_;
}

double LatencyHistogram::QuantileNs(double q) const noexcept {
  if (count_ == 0) return 0.0;
  const auto target = std::max<uint64_t>(
      1, static_cast<uint64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(count_))));
  uint64_t acc = 0;
  for (int b = 0; b < kBuckets; ++b) {
    acc += counts_[static_cast<size_t>(b)];
    if (acc >= target) {
      const double mid = 0.5 * static_cast<double>(BucketLow(b) + BucketHigh(b) - 1);
      return std::clamp(mid, static_cast<double>(min_ns_), static_cast<double>(max_ns_));
    }
  }
  return static_cast<double>(max_ns_);
}

nlohmann::json LatencyHistogram::SummaryUs() const {
  auto us = [&](double ns) { return count_ ? nlohmann::json(ns / 1e3) : nlohmann::json(nullptr); };
  return {{"p50", us(QuantileNs(0.5))},
          {"p99", us(QuantileNs(0.99))},
          {"p999", us(QuantileNs(0.999))},
          {"max", us(static_cast<double>(max_ns()))},
          {"mean", us(mean_ns())},
          {"samples", count_}};
}

nlohmann::json LatencyHistogram::BinsUs() const {
  nlohmann::json h = {{"edges", nlohmann::json::array()}, {"counts", nlohmann::json::array()}};
  if (count_ == 0) return h;
  const double top_ns = std::max(1.2 * QuantileNs(0.999), 1.0);
  constexpr int kBins = 40;
  std::vector<uint64_t> bins(kBins, 0);
  uint64_t beyond = 0;
  for (int b = 0; b < kBuckets; ++b) {
    const uint32_t c = counts_[static_cast<size_t>(b)];
    if (c == 0) continue;
    // A bucket is attributed to the bin of its midpoint (buckets are 0.4 % wide).
    const double mid = 0.5 * static_cast<double>(BucketLow(b) + BucketHigh(b) - 1);
    if (mid > top_ns) {
      beyond += c;
      continue;
    }
    bins[static_cast<size_t>(std::clamp(mid / top_ns * kBins, 0.0, kBins - 1.0))] += c;
  }
  for (int i = 0; i <= kBins; ++i) h["edges"].push_back(top_ns / 1e3 * i / kBins);
  h["counts"] = bins;
  h["beyond_last_edge"] = beyond;
  h["max"] = static_cast<double>(max_ns_) / 1e3;
  return h;
}

}  // namespace dofc::runtime
