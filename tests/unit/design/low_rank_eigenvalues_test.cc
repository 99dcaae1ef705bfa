// LowRankEigenvalues and BatchedLowRankEigenvectors against Eigen's EigenSolver (the reference
// dense solver) on A = A0 + U V^T: A0 of seeded random lightly damped oscillators (2 x 2 blocks),
// an overdamped one (a 2 x 2 block with two real eigenvalues) and first-order states (1 x 1
// blocks), U V^T of rank 3.
#include "design/low_rank_eigenvalues.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "design/low_rank_eigenvectors.hpp"
#include "modal/dense_lapack.hpp"

namespace dofc::design {
namespace {

using Complex = std::complex<double>;

struct Problem {
  Eigen::MatrixXd a0, u, vt, a;
  std::vector<std::vector<int>> blocks;
};

// `oscillators` modes of frequencies in [1, 100] rad/s and damping 0.5-2 %, one overdamped
// oscillator, three first-order states; the feedback scaled so that it moves the low modes'
// poles by about their own damping.
Problem Make(int oscillators, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> freq(1.0, 100.0), zeta(0.005, 0.02);
  std::normal_distribution<double> g(0.0, 1.0);
  Problem p;
  const Eigen::Index m = 2 * oscillators + 2 + 3, n = 3;
  p.a0 = Eigen::MatrixXd::Zero(m, m);
  Eigen::Index at = 0;
  for (int k = 0; k < oscillators; ++k, at += 2) {
    const double w = freq(rng);
    p.a0(at, at + 1) = 1.0;
    p.a0(at + 1, at) = -w * w;
    p.a0(at + 1, at + 1) = -2.0 * zeta(rng) * w;
    p.blocks.push_back({static_cast<int>(at), static_cast<int>(at + 1)});
  }
  p.a0(at, at + 1) = 1.0;  // overdamped: s^2 + 5 s + 1, two real poles
  p.a0(at + 1, at) = -1.0;
  p.a0(at + 1, at + 1) = -5.0;
  p.blocks.push_back({static_cast<int>(at), static_cast<int>(at + 1)});
  at += 2;
  for (int k = 0; k < 3; ++k, ++at) {
    p.a0(at, at) = -10.0 * (k + 1);
    p.blocks.push_back({static_cast<int>(at)});
  }
  p.u.resize(m, n);
  p.vt.resize(n, m);
  for (Eigen::Index i = 0; i < m * n; ++i) {
    p.u(i) = 0.3 * g(rng);
    p.vt(i) = 0.3 * g(rng);
  }
  p.a = p.a0 + p.u * p.vt;
  return p;
}

// Distance of z to the nearest of `ref`, relative to |z| (floor 1).
double NearestRelative(Complex z, const Eigen::VectorXcd& ref) {
  double best = INFINITY;
  for (Eigen::Index i = 0; i < ref.size(); ++i) best = std::min(best, std::abs(ref(i) - z));
  return best / std::max(1.0, std::abs(z));
}

TEST(LowRankEigenvalues, RefinesSinglePrecisionToTheDenseSolversValues) {
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const Problem p = Make(60, seed);
    const Eigen::VectorXcd ref = Eigen::EigenSolver<Eigen::MatrixXd>(p.a, false).eigenvalues();
    Eigen::VectorXcd values;
    ASSERT_TRUE(modal::NonsymmetricEigenvaluesSingle(p.a, values));
    double seed_error = 0.0;
    for (Eigen::Index i = 0; i < values.size(); ++i) {
      seed_error = std::max(seed_error, NearestRelative(values(i), ref));
    }
    EXPECT_GT(seed_error, 1e-9) << "the start values should be single precision only";
    LowRankEigenvalueStats stats;
    ASSERT_TRUE(LowRankEigenvalues(p.a0, p.blocks, p.u, p.vt, p.a.norm(), values, &stats));
    EXPECT_GE(stats.sweeps, 2);
    EXPECT_LE(stats.sweeps, kLowRankMaxSteps);
    ASSERT_EQ(values.size(), ref.size());
    int real = 0;
    for (Eigen::Index i = 0; i < values.size(); ++i) {
      EXPECT_LT(NearestRelative(values(i), ref), 1e-10) << "value " << values(i);
      EXPECT_LT(NearestRelative(ref(i), values), 1e-10) << "reference " << ref(i);
      real += values(i).imag() == 0.0 ? 1 : 0;
      if (values(i).imag() > 0.0) {
        ASSERT_LT(i + 1, values.size());
        EXPECT_EQ(values(i + 1), std::conj(values(i)));
      }
    }
    EXPECT_GE(real, 5);  // the overdamped pair and the three first-order states at least
  }
}

TEST(LowRankEigenvalues, RefusesWhatItCannotVouchFor) {
  const Problem p = Make(40, 11);
  const double norm = p.a.norm();
  Eigen::VectorXcd seeds;
  ASSERT_TRUE(modal::NonsymmetricEigenvaluesSingle(p.a, seeds));
  std::vector<Eigen::Index> pairs;  // index of each pair's first value
  for (Eigen::Index i = 0; i < seeds.size(); ++i) {
    if (seeds(i).imag() > 0.0) pairs.push_back(i);
  }
  ASSERT_GE(pairs.size(), 2u);
  Eigen::VectorXcd values = seeds;
  ASSERT_TRUE(LowRankEigenvalues(p.a0, p.blocks, p.u, p.vt, norm, values));

  // Two starts on one eigenvalue: both reach it, and the one they left is missing.
  values = seeds;
  values(pairs[1]) = seeds(pairs[0]);
  values(pairs[1] + 1) = seeds(pairs[0] + 1);
  EXPECT_FALSE(LowRankEigenvalues(p.a0, p.blocks, p.u, p.vt, norm, values));
  // Not LAPACK's layout (a pair's conjugate first).
  values = seeds;
  std::swap(values(pairs[0]), values(pairs[0] + 1));
  EXPECT_FALSE(LowRankEigenvalues(p.a0, p.blocks, p.u, p.vt, norm, values));
  // A start far from every eigenvalue: it does not come back within the allowed move.
  values = seeds;
  values(pairs[0]) += Complex(0.0, 1e-2 * norm);
  values(pairs[0] + 1) = std::conj(values(pairs[0]));
  EXPECT_FALSE(LowRankEigenvalues(p.a0, p.blocks, p.u, p.vt, norm, values));
  // A block of three states: not the structure it is for.
  std::vector<std::vector<int>> merged = p.blocks;
  merged[0].push_back(merged[1][0]);
  merged[1].erase(merged[1].begin());
  values = seeds;
  EXPECT_FALSE(LowRankEigenvalues(p.a0, merged, p.u, p.vt, norm, values));
}

// The batched vectors are the dense solver's vectors, also for a mode the feedback does not see
// (its rows of U and columns of V^T zero: its pole is the open loop's, where S(z) has no pole).
TEST(BatchedLowRankEigenvectors, AreTheDenseSolversVectors) {
  Problem p = Make(30, 5);
  p.u.row(0).setZero();  // mode 1 (states 0, 1) unseen
  p.u.row(1).setZero();
  p.vt.col(0).setZero();
  p.vt.col(1).setZero();
  p.a = p.a0 + p.u * p.vt;
  const double norm = p.a.norm();
  Eigen::EigenSolver<Eigen::MatrixXd> ref(p.a);
  Eigen::VectorXcd values;
  ASSERT_TRUE(modal::NonsymmetricEigenvaluesSingle(p.a, values));
  ASSERT_TRUE(LowRankEigenvalues(p.a0, p.blocks, p.u, p.vt, norm, values));
  const Complex unseen(p.a0(1, 1) / 2.0, std::sqrt(-p.a0(1, 0) - p.a0(1, 1) * p.a0(1, 1) / 4.0));
  std::vector<Eigen::Index> wanted;
  Eigen::Index unseen_at = -1;
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    if (values(i).imag() < 0.0) continue;
    if (std::abs(values(i) - unseen) < 1e-12 * std::abs(unseen)) unseen_at = i;
    wanted.push_back(i);
  }
  ASSERT_GE(unseen_at, 0) << "the unseen mode keeps its open-loop pole";
  Eigen::MatrixXcd vectors;
  const std::vector<size_t> missed =
      BatchedLowRankEigenvectors(p.a0, p.blocks, p.u, p.vt, values, wanted, norm, vectors);
  EXPECT_TRUE(missed.empty());
  const Eigen::VectorXcd ref_values = ref.eigenvalues();
  const Eigen::MatrixXcd ref_vectors = ref.eigenvectors();
  for (size_t k = 0; k < wanted.size(); ++k) {
    const Complex lambda = values(wanted[k]);
    Eigen::Index nearest = 0;
    (ref_values.array() - lambda).abs().minCoeff(&nearest);
    const Eigen::VectorXcd x = vectors.col(static_cast<Eigen::Index>(k));
    const Eigen::VectorXcd y = ref_vectors.col(nearest).normalized();
    EXPECT_NEAR(x.norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(y.dot(x)), 1.0, 1e-9) << "eigenvalue " << lambda;
    EXPECT_LT((p.a * x - lambda * x).norm(), kLowRankResidual * norm);
    if (wanted[k] == unseen_at) {  // the open-loop mode shape, nothing elsewhere
      EXPECT_NEAR(x.head(2).norm(), 1.0, 1e-12);
    }
  }
  // A value that is not an eigenvalue: its vector misses the residual bound and is returned.
  Eigen::VectorXcd off = values;
  off(wanted[3]) += Complex(0.05 * std::abs(values(wanted[3])), 0.0);
  EXPECT_EQ(BatchedLowRankEigenvectors(p.a0, p.blocks, p.u, p.vt, off, wanted, norm, vectors),
            std::vector<size_t>{3});
}

}  // namespace
}  // namespace dofc::design
