#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>

namespace dofc::runtime {

/// A streaming histogram of durations (log-linear buckets, as HDR histograms have): constant
/// memory (~17 kB) and O(1) per sample whatever the run's length, quantiles within 0.4 % of
/// the exact order statistic. Values are in ns, clamped to [0, 2^40 ns ≈ 18 min]; count, sum,
/// min and max are exact. Not thread-safe; Add never throws and never allocates.
class LatencyHistogram {
 public:
  /// Records one duration [ns]; negative values count as 0.
  void Add(int64_t ns) noexcept;
  /// Adds every sample of `other` (same bucket layout).
  void Merge(const LatencyHistogram& other) noexcept;

  uint64_t count() const { return count_; }
  /// Exact extremes [ns]; 0 when empty.
  int64_t min_ns() const { return count_ ? min_ns_ : 0; }
  int64_t max_ns() const { return count_ ? max_ns_ : 0; }
  double mean_ns() const { return count_ ? static_cast<double>(sum_ns_) / static_cast<double>(count_) : 0.0; }

  /// The q-quantile [ns] (q in [0, 1]): the midpoint of the bucket holding the ceil(q·count)-th
  /// smallest sample, clamped to [min, max] (so q = 1 is the exact max). 0 when empty.
  double QuantileNs(double q) const noexcept;

  /// {"p50","p99","p999","max","mean","samples"} in µs; quantiles and extremes are null when
  /// there is no sample (never a 0 that looks measured).
  nlohmann::json SummaryUs() const;

  /// The report's fixed-bin view (report::HistogramJson's layout): 40 equal bins over
  /// [0, 1.2 × p99.9] µs ("edges": 41, "counts": 40) plus "beyond_last_edge" (samples above the
  /// last edge, which are NOT in the last bin) and "max"; empty arrays when there is no sample.
  nlohmann::json BinsUs() const;

  /// Bucket layout: 2^kSubBits linear sub-buckets per power of two above 2^kSubBits ns.
  static constexpr int kSubBits = 8;
  static constexpr int kMaxBits = 40;
  static constexpr int kBuckets = (kMaxBits - kSubBits + 1) << kSubBits;

  /// The bucket of a value and the [low, high) range of a bucket [ns] (exposed for tests).
  static int BucketOf(int64_t ns) noexcept;
  static int64_t BucketLow(int b) noexcept;
  static int64_t BucketHigh(int b) noexcept;

 private:
  std::array<uint32_t, kBuckets> counts_{};
  uint64_t count_ = 0;
  int64_t sum_ns_ = 0;
  int64_t min_ns_ = 0;
  int64_t max_ns_ = 0;
};

}  // namespace dofc::runtime
