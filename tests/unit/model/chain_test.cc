#include "model/chain.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "model/input_error.hpp"

namespace dofc::model {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const ChainSpec& spec) {
  try {
    MakeChain(spec);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Chain, FixedFixedIsThesisEq258) {
  // Thesis eq. 2.58: K = tridiag(-10, 20, -10), M = I for ten masses.
  const Structure s = MakeChain({10, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
  const Eigen::MatrixXd k(s.stiffness);
  for (int i = 0; i < 10; ++i) {
    EXPECT_DOUBLE_EQ(k(i, i), 20.0);
    if (i > 0) {
      EXPECT_DOUBLE_EQ(k(i, i - 1), -10.0);
    }
  }
  EXPECT_DOUBLE_EQ(k.sum(), 20.0);  // only the two end springs reach the ground
  EXPECT_TRUE(Eigen::MatrixXd(s.mass).isIdentity());
}

TEST(Chain, CantileverIsThesisEq343) {
  // Thesis eq. 3.43: last diagonal entry 10 (free end), masses 2.0 ... 1.1 (eq. 3.42).
  std::vector<double> m;
  for (int i = 0; i < 10; ++i) m.push_back(2.0 - 0.1 * i);
  const Structure s = MakeChain({0, m, {10.0}, ChainSpec::Boundary::kFixedFree});
  ASSERT_EQ(s.dof(), 10);
  const Eigen::MatrixXd k(s.stiffness);
  EXPECT_DOUBLE_EQ(k(0, 0), 20.0);
  EXPECT_DOUBLE_EQ(k(9, 9), 10.0);
  EXPECT_DOUBLE_EQ(k.sum(), 10.0);
  EXPECT_DOUBLE_EQ(s.mass.coeff(9, 9), 1.1);
}

TEST(Chain, FreeFreeHasNoGroundSprings) {
  const Structure s = MakeChain({4, {1.0}, {3.0}, ChainSpec::Boundary::kFreeFree});
  const Eigen::MatrixXd k(s.stiffness);
  EXPECT_NEAR(k.rowwise().sum().cwiseAbs().maxCoeff(), 0.0, 1e-15);  // rigid-body mode
  EXPECT_DOUBLE_EQ(k(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(k(1, 1), 6.0);
}

TEST(Chain, PerSpringValues) {
  const Structure s = MakeChain({2, {1.0, 2.0}, {1.0, 2.0, 3.0}, ChainSpec::Boundary::kFixedFixed});
  const Eigen::MatrixXd k(s.stiffness);
  EXPECT_DOUBLE_EQ(k(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(k(1, 1), 5.0);
  EXPECT_DOUBLE_EQ(k(0, 1), -2.0);
}

TEST(Chain, AnalyticFrequenciesOfTable21) {
  // First column of Table 2-1: 0.90, 1.78, 2.63, 3.42, 4.14, 4.78, 5.32, 5.75, 6.07, 6.26.
  const Eigen::VectorXd w =
      UniformChainFrequencies(10, 1.0, 10.0, ChainSpec::Boundary::kFixedFixed, 10);
  const double table[] = {0.90, 1.78, 2.63, 3.42, 4.14, 4.78, 5.32, 5.75, 6.07, 6.26};
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(w(i), table[i], 0.006) << "mode " << i + 1;
  const Eigen::VectorXd f = UniformChainFrequencies(10, 1.0, 10.0, ChainSpec::Boundary::kFreeFree, 2);
  EXPECT_DOUBLE_EQ(f(0), 0.0);
}

TEST(Chain, RefusesWrongCounts) {
  EXPECT_THAT(ErrorOf({10, {1.0}, {10.0, 10.0, 10.0}, ChainSpec::Boundary::kFixedFixed}),
              HasSubstr("got 3 springs, expected 1 or 11 (10 masses FIXED_FIXED)"));
  EXPECT_THAT(ErrorOf({3, {1.0, 2.0}, {1.0}, ChainSpec::Boundary::kFixedFree}),
              HasSubstr("got 2 masses, expected 1 or 3"));
  EXPECT_THAT(ErrorOf({3, {1.0, -2.0, 1.0}, {1.0}, ChainSpec::Boundary::kFixedFree}),
              HasSubstr("masses[2] = -2 must be positive and finite"));
  EXPECT_THAT(ErrorOf({1, {1.0}, {1.0}, ChainSpec::Boundary::kFreeFree}),
              HasSubstr("FREE_FREE chain needs at least 2 masses"));
  EXPECT_THAT(ErrorOf({0, {}, {1.0}, ChainSpec::Boundary::kFixedFree}), HasSubstr("dof >= 1"));
}

// `masses: [-1]` stands for every mass: it was expanded unchecked, and M = -I reached the
// structure validator, whose message named no scenario file.
TEST(Chain, RefusesASingleValueForAllThatIsNotPositive) {
  EXPECT_EQ(ErrorOf({10, {-1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed}),
            "Chain: masses[1] = -1 must be positive and finite");
  EXPECT_EQ(ErrorOf({10, {1.0}, {std::nan("")}, ChainSpec::Boundary::kFixedFixed}),
            "Chain: springs[1] = nan must be positive and finite");
}

// dof: 100000000 was std::bad_alloc (exit 1) while the lists were expanded.
TEST(Chain, RefusesAChainThatCannotFitInMemoryBeforeAllocatingIt) {
  EXPECT_THAT(ErrorOf({100'000'000, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed}),
              HasSubstr("Chain: N = 1e+08 DOF (4e+08 stored entries) needs ~93.1 GB as a sparse "
                        "model"));
}

}  // namespace
}  // namespace dofc::model
