#include "sim/interlock.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>

namespace dofc::sim {
namespace {

using ::testing::HasSubstr;

TEST(Interlock, PassesWithinTheLimits) {
  Interlock il({100.0, 50.0}, 2.0);
  EXPECT_TRUE(il.CheckCommand(0, Eigen::Vector2d(10.0, -49.9)));
  EXPECT_TRUE(il.CheckState(1, Eigen::Vector4d(1, 2, 3, 4), 199.9));
  EXPECT_FALSE(il.tripped());
  EXPECT_EQ(il.trip().Reason(), "no trip");
}

TEST(Interlock, NonFiniteForceTripsBeforeItActs) {
  Interlock il({}, 1.0);
  EXPECT_FALSE(il.CheckCommand(7, Eigen::Vector2d(0.0, std::nan(""))));
  ASSERT_TRUE(il.tripped());
  EXPECT_EQ(il.trip().kind, TripKind::kNonFiniteForce);
  EXPECT_EQ(il.trip().step, 7);
  EXPECT_EQ(il.trip().pair, 1);
  EXPECT_THAT(il.trip().Reason(), HasSubstr("non-finite commanded force nan of pair 2 at step 7"));
  EXPECT_STREQ(TripKindName(il.trip().kind), "non_finite_force");
}

TEST(Interlock, ForceLimitNamesThePairAndTheLimit) {
  Interlock il({100.0, 5.0}, 1.0);
  EXPECT_FALSE(il.CheckCommand(3, Eigen::Vector2d(-6.0, 1.0)));
  EXPECT_EQ(il.trip().kind, TripKind::kForceLimit);
  EXPECT_THAT(il.trip().Reason(),
              HasSubstr("commanded force -6 N of pair 1 beyond safety.max_force = 5 N at step 3"));
  // Once tripped, it stays tripped.
  EXPECT_FALSE(il.CheckCommand(4, Eigen::Vector2d(0.0, 0.0)));
  EXPECT_EQ(il.trip().step, 3);
}

TEST(Interlock, NoForceLimitByDefault) {
  Interlock il({}, 1.0);
  EXPECT_TRUE(il.CheckCommand(0, Eigen::Vector2d(1e12, -1e12)));
}

TEST(Interlock, EnergyAboveTheRatioTrips) {
  Interlock il({100.0, 0.0}, 1.5);
  EXPECT_TRUE(il.CheckState(10, Eigen::Vector2d(1, 1), 150.0));
  EXPECT_FALSE(il.CheckState(11, Eigen::Vector2d(1, 1), 150.1));
  EXPECT_EQ(il.trip().kind, TripKind::kEnergy);
  EXPECT_DOUBLE_EQ(il.trip().limit, 150.0);
  EXPECT_THAT(il.trip().Reason(),
              HasSubstr("energy 150.1 > safety.max_energy_ratio x E(0) = 150 at step 11"));
}

TEST(Interlock, ZeroInitialEnergyDisablesTheEnergyCheckOnly) {
  Interlock il({100.0, 0.0}, 0.0);
  EXPECT_TRUE(il.CheckState(1, Eigen::Vector2d(1, 1), 1e30));
  EXPECT_FALSE(il.CheckState(2, Eigen::Vector2d(std::numeric_limits<double>::infinity(), 0), 1.0));
  EXPECT_EQ(il.trip().kind, TripKind::kNonFiniteState);
  EXPECT_THAT(il.trip().Reason(), HasSubstr("non-finite plant state at step 2"));
}

}  // namespace
}  // namespace dofc::sim
