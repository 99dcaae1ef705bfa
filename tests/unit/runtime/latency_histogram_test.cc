#include "runtime/latency_histogram.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace dofc::runtime {
namespace {

// The exact order statistic the histogram approximates: the ceil(q n)-th smallest.
double ExactQuantile(std::vector<int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  const auto k = std::max<size_t>(1, static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))));
  return static_cast<double>(v[k - 1]);
}

TEST(LatencyHistogram, BucketsTileTheRangeWithoutGapsOrOverlap) {
  for (int b = 0; b + 1 < LatencyHistogram::kBuckets; ++b) {
    ASSERT_EQ(LatencyHistogram::BucketHigh(b), LatencyHistogram::BucketLow(b + 1)) << "bucket " << b;
    ASSERT_EQ(LatencyHistogram::BucketOf(LatencyHistogram::BucketLow(b)), b);
    ASSERT_EQ(LatencyHistogram::BucketOf(LatencyHistogram::BucketHigh(b) - 1), b);
  }
  // Relative width at most 2^-kSubBits above the exact range.
  for (int b = 256; b < LatencyHistogram::kBuckets; b += 97) {
    const double lo = static_cast<double>(LatencyHistogram::BucketLow(b));
    const double w = static_cast<double>(LatencyHistogram::BucketHigh(b)) - lo;
    EXPECT_LE(w / lo, 1.0 / 256.0 + 1e-12) << "bucket " << b;
  }
}

TEST(LatencyHistogram, QuantilesWithinHalfAPercentOfTheExactOrderStatistic) {
  std::mt19937_64 rng(20261217);
  std::lognormal_distribution<double> lat(std::log(300e3), 0.8);  // ~300 us, heavy right tail
  std::vector<int64_t> v;
  LatencyHistogram h;
  for (int i = 0; i < 200000; ++i) {
    v.push_back(static_cast<int64_t>(lat(rng)));
    h.Add(v.back());
  }
  for (double q : {0.0, 0.01, 0.5, 0.9, 0.99, 0.999, 1.0}) {
    const double exact = ExactQuantile(v, q);
    EXPECT_NEAR(h.QuantileNs(q), exact, 0.005 * exact) << "q = " << q;
  }
  EXPECT_EQ(h.count(), v.size());
  EXPECT_EQ(h.max_ns(), *std::max_element(v.begin(), v.end()));
  EXPECT_EQ(h.min_ns(), *std::min_element(v.begin(), v.end()));
  EXPECT_DOUBLE_EQ(h.QuantileNs(1.0), static_cast<double>(h.max_ns()));
}

TEST(LatencyHistogram, EmptyHasNullSummaryNotZeros) {
  const LatencyHistogram h;
  const nlohmann::json s = h.SummaryUs();
  EXPECT_TRUE(s["p50"].is_null());
  EXPECT_TRUE(s["p999"].is_null());
  EXPECT_TRUE(s["max"].is_null());
  EXPECT_EQ(s["samples"], 0);
  EXPECT_TRUE(h.BinsUs()["counts"].empty());
}

TEST(LatencyHistogram, MergeEqualsAddingEverySample) {
  LatencyHistogram a, b, all;
  for (int64_t i = 1; i < 5000; ++i) {
    const int64_t v = i * i * 37 % 9'000'000;
    (i % 3 ? a : b).Add(v);
    all.Add(v);
  }
  a.Merge(b);
  EXPECT_EQ(a.count(), all.count());
  for (double q : {0.1, 0.5, 0.99}) EXPECT_EQ(a.QuantileNs(q), all.QuantileNs(q));
  EXPECT_EQ(a.max_ns(), all.max_ns());
}

TEST(LatencyHistogram, BinsSayWhatLiesBeyondTheLastEdge) {
  LatencyHistogram h;
  for (int i = 0; i < 999; ++i) h.Add(100'000 + i);  // ~100 us
  h.Add(7'152'000);                                  // one outlier at 7152 us
  const nlohmann::json bins = h.BinsUs();
  ASSERT_EQ(bins["edges"].size(), 41u);
  ASSERT_EQ(bins["counts"].size(), 40u);
  uint64_t in_bins = 0;
  for (const auto& c : bins["counts"]) in_bins += c.get<uint64_t>();
  EXPECT_EQ(in_bins + bins["beyond_last_edge"].get<uint64_t>(), 1000u);
  EXPECT_EQ(bins["beyond_last_edge"], 1u);
  EXPECT_DOUBLE_EQ(bins["max"].get<double>(), 7152.0);
}

TEST(LatencyHistogram, NegativeAndHugeValuesAreClampedNotLost) {
  LatencyHistogram h;
  h.Add(-5);
  h.Add(int64_t{1} << 50);
  EXPECT_EQ(h.count(), 2u);
  EXPECT_EQ(h.min_ns(), 0);
  EXPECT_EQ(h.max_ns(), (int64_t{1} << 40) - 1);
}

}  // namespace
}  // namespace dofc::runtime
