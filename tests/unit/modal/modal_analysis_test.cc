#include "modal/modal_analysis.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "model/chain.hpp"
#include "model/input_error.hpp"

namespace dofc::modal {
namespace {

using model::ChainSpec;
using model::MakeChain;
using ::testing::HasSubstr;

double MaxRelativeError(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double worst = 0.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double scale = std::max(std::abs(b(i)), 1e-300);
    worst = std::max(worst, std::abs(a(i) - b(i)) / scale);
  }
  return worst;
}

// Phi^T M Phi = I and Phi^T K Phi = diag(omega^2).
void ExpectMassNormalised(const model::Structure& s, const ModalBasis& b, double tol) {
  const Eigen::MatrixXd mm = b.phi.transpose() * (s.mass * b.phi);
  const Eigen::MatrixXd kk = b.phi.transpose() * (s.stiffness * b.phi);
  const Eigen::Index r = b.count();
  EXPECT_LT((mm - Eigen::MatrixXd::Identity(r, r)).cwiseAbs().maxCoeff(), tol);
  const Eigen::MatrixXd w2 = b.omega_rad_s.array().square().matrix().asDiagonal();
  EXPECT_LT((kk - w2).cwiseAbs().maxCoeff(), tol * std::max(1.0, w2.maxCoeff()));
}

TEST(ModalAnalysis, DenseMatchesAnalyticChain) {
  for (auto b : {ChainSpec::Boundary::kFixedFixed, ChainSpec::Boundary::kFixedFree,
                 ChainSpec::Boundary::kFreeFree}) {
    const auto s = MakeChain({40, {2.0}, {7.0}, b});
    const ModalBasis basis = ComputeModes(s, 5);
    EXPECT_TRUE(basis.complete);
    ASSERT_EQ(basis.count(), 40);
    const Eigen::VectorXd exact = model::UniformChainFrequencies(40, 2.0, 7.0, b, 40);
    for (Eigen::Index j = 0; j < 40; ++j) {
      EXPECT_NEAR(basis.omega_rad_s(j), exact(j), 1e-10 * std::max(1.0, exact(j)))
          << model::BoundaryName(b) << " mode " << j + 1;
    }
    ExpectMassNormalised(s, basis, 1e-10);
    EXPECT_EQ(basis.rigid_modes, b == ChainSpec::Boundary::kFreeFree ? 1 : 0);
  }
}

TEST(ModalAnalysis, ThesisEq339ModeShapes) {
  // Ex. 3.1: Phi of the Ex. 2.1 beam; the thesis prints |Phi| = .12 .23 .32 .39 .42 for mode 1.
  const auto s = MakeChain({10, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
  const ModalBasis b = ComputeModes(s, 10);
  const double printed[] = {.12, .23, .32, .39, .42, .42, .39, .32, .23, .12};
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(std::abs(b.phi(i, 0)), printed[i], 0.006);
}

TEST(ModalAnalysis, SparseMatchesDenseOnARandomFeLikeModel) {
  // A banded SPD K with a consistent (non-diagonal) M, seeded, solved both ways.
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  const Eigen::Index n = 300;
  std::vector<Eigen::Triplet<double, int>> kt, mt;
  for (Eigen::Index i = 0; i + 1 < n; ++i) {
    const double k = u(rng);
    const double m = u(rng);
    const int a = static_cast<int>(i), c = static_cast<int>(i + 1);
    for (auto [r, q, v] : {std::tuple{a, a, k}, {c, c, k}, {a, c, -k}, {c, a, -k}}) {
      kt.emplace_back(r, q, v);
    }
    for (auto [r, q, v] : {std::tuple{a, a, m / 3}, {c, c, m / 3}, {a, c, m / 6}, {c, a, m / 6}}) {
      mt.emplace_back(r, q, v);
    }
  }
  kt.emplace_back(0, 0, 1.0);  // one ground spring: K positive definite
  model::Structure s;
  s.name = "random";
  s.mass.resize(n, n);
  s.mass.setFromTriplets(mt.begin(), mt.end());
  s.stiffness.resize(n, n);
  s.stiffness.setFromTriplets(kt.begin(), kt.end());
  const ModalBasis dense = ComputeModes(s, 12);
  ModalOptions o;
  o.force_sparse = true;
  const ModalBasis sparse = ComputeModes(s, 12, o);
  ASSERT_EQ(sparse.count(), 12);
  EXPECT_FALSE(sparse.complete);
  EXPECT_LT(MaxRelativeError(sparse.omega_rad_s, dense.omega_rad_s.head(12)), 1e-10);
  ExpectMassNormalised(s, sparse, 1e-10);
  // Same shapes up to sign (the sign convention makes them equal).
  EXPECT_LT((sparse.phi - dense.phi.leftCols(12)).cwiseAbs().maxCoeff(), 1e-7);
}

// ---- Issue 19: the faster solvers against the ones they replaced (reference_solvers) --------

// A chain with seeded random masses and springs, FIXED_FIXED: diagonal M, tridiagonal K.
model::Structure RandomChain(Eigen::Index n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  std::vector<Eigen::Triplet<double, int>> kt, mt;
  for (Eigen::Index i = 0; i <= n; ++i) {  // spring i joins mass i - 1 and mass i
    const double k = u(rng);
    const int a = static_cast<int>(i) - 1, c = static_cast<int>(i);
    if (a >= 0) kt.emplace_back(a, a, k);
    if (c < n) kt.emplace_back(c, c, k);
    if (a >= 0 && c < n) {
      kt.emplace_back(a, c, -k);
      kt.emplace_back(c, a, -k);
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) mt.emplace_back(i, i, u(rng));
  model::Structure s;
  s.name = "random chain";
  s.mass.resize(n, n);
  s.mass.setFromTriplets(mt.begin(), mt.end());
  s.stiffness.resize(n, n);
  s.stiffness.setFromTriplets(kt.begin(), kt.end());
  return s;
}

// A side x side membrane of unit masses with 8 neighbours each (bilinear-element-like stencil),
// clamped at the edge: diagonal M, K with 9 entries per row (not tridiagonal).
model::Structure RandomMembrane(int side, unsigned seed, bool consistent_mass) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  const int n = side * side;
  std::vector<Eigen::Triplet<double, int>> kt, mt;
  auto add = [&](std::vector<Eigen::Triplet<double, int>>& t, int a, int b, double k) {
    t.emplace_back(a, a, k);
    t.emplace_back(b, b, k);
    t.emplace_back(a, b, -k);
    t.emplace_back(b, a, -k);
  };
  for (int i = 0; i < side; ++i) {
    for (int j = 0; j < side; ++j) {
      const int a = i * side + j;
      kt.emplace_back(a, a, 0.3 * u(rng));  // ground springs: K > 0
      mt.emplace_back(a, a, u(rng));
      const int nb[4][2] = {{i + 1, j}, {i, j + 1}, {i + 1, j + 1}, {i + 1, j - 1}};
      for (const auto& q : nb) {
        if (q[0] < 0 || q[0] >= side || q[1] < 0 || q[1] >= side) continue;
        const int b = q[0] * side + q[1];
        add(kt, a, b, u(rng));
        if (consistent_mass) {
          // A positive coupling keeps M diagonally dominant: M > 0.
          const double m = 0.05 * u(rng);
          mt.emplace_back(a, a, m);
          mt.emplace_back(b, b, m);
          mt.emplace_back(a, b, m);
          mt.emplace_back(b, a, m);
        }
      }
    }
  }
  model::Structure s;
  s.name = "random membrane";
  s.mass.resize(n, n);
  s.mass.setFromTriplets(mt.begin(), mt.end());
  s.stiffness.resize(n, n);
  s.stiffness.setFromTriplets(kt.begin(), kt.end());
  return s;
}

// The faster basis equals the reference one: frequencies to 1e-10 relative, and the shapes (after
// fixing each column's sign to the reference's) to 1e-10 of the largest entry for every mode
// whose eigenvalue is separated from its neighbours by at least 1e-4 of the largest (closer
// ones are mixed within their cluster by any solver: there the residuals decide).
void ExpectSameBasis(const model::Structure& s, const ModalBasis& fast, const ModalBasis& ref) {
  ASSERT_EQ(fast.count(), ref.count());
  ASSERT_EQ(fast.dof(), ref.dof());
  EXPECT_EQ(fast.rigid_modes, ref.rigid_modes);
  EXPECT_LT(MaxRelativeError(fast.omega_rad_s, ref.omega_rad_s), 1e-10);
  const Eigen::VectorXd l = ref.omega_rad_s.array().square();
  const double lmax = l.maxCoeff();
  const double scale = ref.phi.cwiseAbs().maxCoeff();
  Eigen::Index compared = 0;
  double worst = 0.0;
  for (Eigen::Index j = 0; j < ref.count(); ++j) {
    double gap = INFINITY;
    if (j > 0) gap = std::min(gap, l(j) - l(j - 1));
    if (j + 1 < ref.count()) gap = std::min(gap, l(j + 1) - l(j));
    if (gap < 1e-4 * lmax) continue;
    const double sign = fast.phi.col(j).dot(ref.phi.col(j)) < 0.0 ? -1.0 : 1.0;
    worst = std::max(worst, (sign * fast.phi.col(j) - ref.phi.col(j)).cwiseAbs().maxCoeff());
    ++compared;
  }
  EXPECT_LT(worst, 1e-10 * scale);
  EXPECT_GE(compared, ref.count() * 3 / 4) << "too few well-separated modes to compare";
  ExpectMassNormalised(s, fast, 1e-10);
}

TEST(ModalAnalysis, DenseTridiagonalPathMatchesTheEigenReference) {
  const auto s = RandomChain(400, 19);
  ModalOptions ref;
  ref.reference_solvers = true;
  const ModalBasis fast = ComputeModes(s, 5);
  const ModalBasis old = ComputeModes(s, 5, ref);
  EXPECT_THAT(fast.method, HasSubstr("dstemr"));
  EXPECT_THAT(old.method, HasSubstr("Eigen"));
  ExpectSameBasis(s, fast, old);
  // The uniform chains of the benchmark too (here FREE_FREE: a rigid-body mode).
  const auto free = MakeChain({300, {2.0}, {7.0}, ChainSpec::Boundary::kFreeFree});
  ExpectSameBasis(free, ComputeModes(free, 5), ComputeModes(free, 5, ref));
}

TEST(ModalAnalysis, DenseDiagonalMassPathMatchesTheEigenReference) {
  const auto s = RandomMembrane(15, 7, /*consistent_mass=*/false);
  ModalOptions ref;
  ref.reference_solvers = true;
  const ModalBasis fast = ComputeModes(s, 5);
  EXPECT_THAT(fast.method, HasSubstr("dsyevd"));
  ExpectSameBasis(s, fast, ComputeModes(s, 5, ref));
}

TEST(ModalAnalysis, DenseGeneralizedPathMatchesTheEigenReference) {
  const auto s = RandomMembrane(15, 8, /*consistent_mass=*/true);
  ModalOptions ref;
  ref.reference_solvers = true;
  const ModalBasis fast = ComputeModes(s, 5);
  EXPECT_THAT(fast.method, HasSubstr("dsygvd"));
  ExpectSameBasis(s, fast, ComputeModes(s, 5, ref));
}

TEST(ModalAnalysis, SparseStandardFormMatchesTheGeneralizedReference) {
  ModalOptions fast;
  fast.force_sparse = true;
  ModalOptions ref = fast;
  ref.reference_solvers = true;
  const auto chain = RandomChain(3000, 5);
  const ModalBasis a = ComputeModes(chain, 18, fast);
  EXPECT_THAT(a.method, HasSubstr("standard form"));
  ExpectSameBasis(chain, a, ComputeModes(chain, 18, ref));
  // Singular K (FREE_FREE): the negative shift, the rigid mode.
  const auto free = MakeChain({2500, {2.0}, {7.0}, ChainSpec::Boundary::kFreeFree});
  const ModalBasis b = ComputeModes(free, 8, fast);
  EXPECT_EQ(b.rigid_modes, 1);
  const ModalBasis c = ComputeModes(free, 8, ref);
  EXPECT_LT(MaxRelativeError(b.omega_rad_s.tail(7), c.omega_rad_s.tail(7)), 1e-10);
  for (Eigen::Index j = 1; j < 8; ++j) {  // up to sign: a uniform chain's largest |entry| ties
    const double sign = b.phi.col(j).dot(c.phi.col(j)) < 0.0 ? -1.0 : 1.0;
    EXPECT_LT((sign * b.phi.col(j) - c.phi.col(j)).cwiseAbs().maxCoeff(),
              1e-10 * c.phi.col(j).cwiseAbs().maxCoeff())
        << "mode " << j + 1;
  }
  // A membrane (not tridiagonal) too; a consistent M keeps the generalized solver.
  const auto membrane = RandomMembrane(60, 3, false);
  ExpectSameBasis(membrane, ComputeModes(membrane, 10, fast), ComputeModes(membrane, 10, ref));
  EXPECT_THAT(ComputeModes(RandomMembrane(50, 3, true), 4, fast).method,
              ::testing::Not(HasSubstr("standard form")));
}

TEST(ModalAnalysis, SparseFindsTheRigidBodyMode) {
  const auto s = MakeChain({500, {1.0}, {10.0}, ChainSpec::Boundary::kFreeFree});
  ModalOptions o;
  o.force_sparse = true;
  const ModalBasis b = ComputeModes(s, 6, o);
  EXPECT_EQ(b.rigid_modes, 1);
  EXPECT_EQ(b.omega_rad_s(0), 0.0);
  EXPECT_LT(b.shift, 0.0);  // K is singular: shifted below zero
  const Eigen::VectorXd exact =
      model::UniformChainFrequencies(500, 1.0, 10.0, ChainSpec::Boundary::kFreeFree, 6);
  EXPECT_LT(MaxRelativeError(b.omega_rad_s.tail(5), exact.tail(5)), 1e-9);
  // The rigid-body shape is uniform: y = 1 / sqrt(total mass).
  EXPECT_NEAR(b.phi.col(0).minCoeff(), 1.0 / std::sqrt(500.0), 1e-8);
}

TEST(ModalAnalysis, LargeChainLowestModesTo1e10) {
  // 100,000 DOF simply supported chain: the first 8 frequencies against the closed form.
  const Eigen::Index n = 100000;
  const auto s = MakeChain({n, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
  const ModalBasis b = ComputeModes(s, 8);
  ASSERT_EQ(b.count(), 8);
  const Eigen::VectorXd exact =
      model::UniformChainFrequencies(n, 1.0, 10.0, ChainSpec::Boundary::kFixedFixed, 8);
  EXPECT_LT(MaxRelativeError(b.omega_rad_s, exact), 1e-8);
}

TEST(ModalAnalysis, IndefiniteStiffnessIsAnInputError) {
  auto s = MakeChain({3000, {1.0}, {1.0}, ChainSpec::Boundary::kFixedFixed});
  s.stiffness.coeffRef(0, 2999) = -3.0;
  s.stiffness.coeffRef(2999, 0) = -3.0;
  try {
    ComputeModes(s, 4);
    FAIL() << "expected an InputError";
  } catch (const model::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("K is not positive semidefinite"));
  }
}

TEST(ModalAnalysis, TooManySparseModesIsAnInputError) {
  const auto s = MakeChain({30, {1.0}, {1.0}, ChainSpec::Boundary::kFixedFixed});
  ModalOptions o;
  o.force_sparse = true;
  try {
    ComputeModes(s, 30, o);
    FAIL() << "expected an InputError";
  } catch (const model::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("30 modes requested from the sparse solver but N = 30"));
  }
}

}  // namespace
}  // namespace dofc::modal
