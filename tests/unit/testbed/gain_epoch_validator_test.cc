// The pairs' check of gain rows and whole epochs before adoption (Theorem 2.1's condition).
#include "testbed/gain_epoch_validator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace dofc::nodes {
namespace {

using R = transport::RefusalReason;

// A wire row over `stations` pointing into the vectors (which must outlive it).
struct WireRow {
  std::vector<uint32_t> stations;
  std::vector<double> c1, c2;
  dofc_wire_GainRow row{};
  WireRow(uint32_t station, uint32_t epoch, int64_t activation, std::vector<uint32_t> s,
          std::vector<double> rate, std::vector<double> disp)
      : stations(std::move(s)), c1(std::move(rate)), c2(std::move(disp)) {
    row.station = station;
    row.epoch = epoch;
    row.activation_step = activation;
    row.stations = {static_cast<uint32_t>(stations.size()), static_cast<uint32_t>(stations.size()),
                    stations.data(), false};
    row.rate_gain = {static_cast<uint32_t>(c1.size()), static_cast<uint32_t>(c1.size()), c1.data(),
                     false};
    row.displacement_gain = {static_cast<uint32_t>(c2.size()), static_cast<uint32_t>(c2.size()),
                             c2.data(), false};
  }
};

TEST(GainEpochValidator, AnEpochIsTakenOnlyWhenAllItsRowsAreThereAndItIsSymmetricPsd) {
  GainEpochValidator v(2, {});
  const WireRow r2(2, 1, 0, {2, 9}, {2.0, -0.5}, {1.0, 0.0});
  const WireRow r9(9, 1, 0, {2, 9}, {-0.5, 1.0}, {0.0, 1.0});
  EXPECT_EQ(v.Offer(r2.row, 1, -1, 0), R::kAccepted);
  EXPECT_FALSE(v.TakeReady(0)) << "station 9's row is missing";
  EXPECT_EQ(v.Offer(r9.row, 1, -1, 0), R::kAccepted);
  const auto taken = v.TakeReady(0);
  ASSERT_TRUE(taken);
  EXPECT_EQ(taken->epoch, 1u);
  EXPECT_EQ(taken->rate, (std::vector<double>{2.0, -0.5}));
  EXPECT_EQ(v.Offer(r9.row, 1, 10, 1), R::kAccepted) << "a late row of the epoch in force";

  // Epoch 2: C1 not symmetric -> refused as a whole, epoch 1 stays.
  const WireRow a2(2, 2, 50, {2, 9}, {2.0, -0.5}, {1.0, 0.0});
  const WireRow a9(9, 2, 50, {2, 9}, {0.5, 1.0}, {0.0, 1.0});
  EXPECT_EQ(v.Offer(a2.row, 1, 10, 1), R::kAccepted);
  EXPECT_EQ(v.Offer(a9.row, 1, 10, 1), R::kNotSymmetricPsd);
  EXPECT_FALSE(v.TakeReady(1));
  EXPECT_EQ(v.Offer(a2.row, 1, 10, 1), R::kNotSymmetricPsd) << "the epoch stays refused";
  // Epoch 3: symmetric but indefinite C2.
  const WireRow b2(2, 3, 50, {2, 9}, {1.0, 0.0}, {1.0, 2.0});
  const WireRow b9(9, 3, 50, {2, 9}, {0.0, 1.0}, {2.0, 1.0});
  EXPECT_EQ(v.Offer(b2.row, 1, 10, 1), R::kAccepted);
  EXPECT_EQ(v.Offer(b9.row, 1, 10, 1), R::kNotSymmetricPsd);
  EXPECT_FALSE(v.TakeReady(1));
  // Epoch 4: fine.
  const WireRow c2(2, 4, 50, {2, 9}, {1.0, 0.0}, {1.0, 0.0});
  const WireRow c9(9, 4, 50, {2, 9}, {0.0, 1.0}, {0.0, 1.0});
  EXPECT_EQ(v.Offer(c2.row, 1, 10, 1), R::kAccepted);
  EXPECT_EQ(v.Offer(c9.row, 1, 10, 1), R::kAccepted);
  ASSERT_TRUE(v.TakeReady(1));
}

TEST(GainEpochValidator, RowRulesInOrder) {
  GainEpochValidator v(2, [](dds_instance_handle_t w) { return w == 1; });
  const WireRow first2(2, 1, 0, {2, 9}, {2.0, 0.0}, {1.0, 0.0});
  const WireRow first9(9, 1, 0, {2, 9}, {0.0, 2.0}, {0.0, 1.0});
  ASSERT_EQ(v.Offer(first2.row, 1, -1, 0), R::kAccepted);
  ASSERT_EQ(v.Offer(first9.row, 1, -1, 0), R::kAccepted);
  ASSERT_TRUE(v.TakeReady(0));  // sets the bound: 1e3 x 2.0
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(v.Offer(WireRow(2, 9, 300, {2, 9}, {1.0}, {1.0, 0.0}).row, 1, 200, 1), R::kBadLength);
  EXPECT_EQ(v.Offer(WireRow(2, 9, 300, {2, 2}, {1.0, 0.0}, {1.0, 0.0}).row, 1, 200, 1),
            R::kBadLength);
  EXPECT_EQ(v.Offer(WireRow(2, 9, 300, {5, 9}, {1.0, 0.0}, {1.0, 0.0}).row, 1, 200, 1),
            R::kBadLength)
      << "a row that does not contain its own station";
  EXPECT_EQ(v.Offer(WireRow(2, 9, 300, {2, 9}, {nan, 0.0}, {1.0, 0.0}).row, 1, 200, 1),
            R::kNotFinite);
  EXPECT_EQ(v.Offer(WireRow(2, 9, 300, {2, 9}, {1e6, 0.0}, {1.0, 0.0}).row, 1, 200, 1),
            R::kGainOutOfBound);
  EXPECT_EQ(v.Offer(WireRow(2, 9, 300, {2, 9}, {1999.0, 0.0}, {1.0, 0.0}).row, 1, 200, 1),
            R::kAccepted)
      << "within 1e3 x the first epoch's largest gain";
  EXPECT_EQ(v.Offer(WireRow(2, 0, 300, {2, 9}, {1.0, 0.0}, {1.0, 0.0}).row, 1, 200, 1),
            R::kEpochNotNewer);
  EXPECT_EQ(v.Offer(WireRow(2, 10, 200 + GainEpochValidator::kMaxActivationLeadSteps + 1, {2, 9},
                            {1.0, 0.0}, {1.0, 0.0})
                        .row,
                    1, 200, 1),
            R::kActivationImplausible);
  EXPECT_EQ(v.Offer(WireRow(2, 10, -5, {2, 9}, {1.0, 0.0}, {1.0, 0.0}).row, 1, 200, 1),
            R::kActivationImplausible);
  EXPECT_EQ(v.Offer(WireRow(2, 10, 300, {2, 9}, {1.0, 0.0}, {1.0, 0.0}).row, 7, 200, 1),
            R::kSecondWriter);
  EXPECT_EQ(v.Offer(WireRow(9, 9, 301, {2, 9}, {0.0, 1.0}, {0.0, 1.0}).row, 1, 200, 1),
            R::kInconsistentEpoch)
      << "another activation step than the epoch's first row";
  // An empty own row: not part of the epoch, taken at once.
  EXPECT_EQ(v.Offer(WireRow(2, 11, 300, {}, {}, {}).row, 1, 200, 1), R::kAccepted);
  const auto inactive = v.TakeReady(1);
  ASSERT_TRUE(inactive);
  EXPECT_EQ(inactive->epoch, 11u);
  EXPECT_TRUE(inactive->stations.empty());
}

TEST(GainEpochValidator, SymmetricPsdToleranceIsRelative) {
  Eigen::MatrixXd c(2, 2);
  c << 1e6, 1e6, 1e6, 1e6;  // PSD, singular
  EXPECT_TRUE(GainEpochValidator::SymmetricPsd(c));
  c(0, 1) += 1e-4;  // 1e-10 relative
  EXPECT_TRUE(GainEpochValidator::SymmetricPsd(c));
  c(0, 1) += 1.0;  // 1e-6 relative
  EXPECT_FALSE(GainEpochValidator::SymmetricPsd(c));
  c << 1.0, 0.0, 0.0, -1e-6;
  EXPECT_FALSE(GainEpochValidator::SymmetricPsd(c));
  c(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(GainEpochValidator::SymmetricPsd(c));
}

}  // namespace
}  // namespace dofc::nodes
