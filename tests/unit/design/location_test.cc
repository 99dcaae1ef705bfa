#include "design/location.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <algorithm>
#include <numeric>
#include <random>

#include "design/gain_synthesis.hpp"
#include "model/chain.hpp"

namespace dofc::design {
namespace {

using model::ChainSpec;

modal::ModalBasis Cantilever() {
  std::vector<double> m;
  for (int i = 0; i < 10; ++i) m.push_back(2.0 - 0.1 * i);
  return modal::ComputeModes(model::MakeChain({0, m, {10.0}, ChainSpec::Boundary::kFixedFree}), 10);
}

TEST(Location, ThesisCriterionOnEx32) {
  const auto b = Cantilever();
  EXPECT_EQ(PlaceStations(b, 2, Criterion::kThesis), (std::vector<int>{5, 10}));
  const Eigen::VectorXd rm = RowMinima(b);
  EXPECT_NEAR(LocationIndex(rm, {5, 10}), 0.294, 5e-4);
  EXPECT_NEAR(LocationIndex(rm, {1, 10}), 0.213, 1.5e-3);
  EXPECT_NEAR(LocationIndex(rm, {5, 6}), 0.157, 5e-4);
}

TEST(Location, ControllabilityIsTheColumnNorm) {
  const auto b = Cantilever();
  const Eigen::VectorXd c = Controllability(b, {5, 10});
  ASSERT_EQ(c.size(), 10);
  for (int j = 0; j < 10; ++j) {
    EXPECT_NEAR(c(j), std::hypot(b.phi(4, j), b.phi(9, j)), 1e-15);  // eq. 3.26
  }
}

TEST(Location, ConditioningBeatsTheThesisWhereTiesHideBadChoices) {
  // Ex. 3.1: every station has the same row minimum, so the thesis criterion cannot tell a good
  // pair from a bad one (it takes the first two, adjacent stations); the conditioning criterion
  // finds a pair with sigma_min(Theta_I) 40 times larger: C1 1600 times smaller.
  const auto b = modal::ComputeModes(
      model::MakeChain({10, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed}), 10);
  const Eigen::VectorXd rm = RowMinima(b);
  const auto thesis = ScorePlacement(b, rm, Criterion::kThesis, PlaceStations(b, 2, Criterion::kThesis));
  const auto cond = ScorePlacement(b, rm, Criterion::kConditioning,
                                   PlaceStations(b, 2, Criterion::kConditioning));
  EXPECT_EQ(thesis.stations, (std::vector<int>{1, 2}));
  EXPECT_NEAR(thesis.location_index, cond.location_index, 1e-12);
  EXPECT_GT(cond.sigma_min, 30.0 * thesis.sigma_min);
  // And it is the best pair there is: check all 45.
  double best = 0.0;
  for (int i = 1; i <= 10; ++i) {
    for (int j = i + 1; j <= 10; ++j) {
      best = std::max(best, ConditionOf(StationRows(b, {i, j}).leftCols(2)).sigma_min);
    }
  }
  EXPECT_NEAR(cond.sigma_min, best, 1e-12);
}

TEST(Location, ConditioningFindsGoodSetsOnALargeChain) {
  // 5000 masses, 6 pairs: exhaustive search is out of reach; compare with 2000 seeded random
  // sets: the criterion's sigma_min beats all of them.
  const auto s = model::MakeChain({5000, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFree});
  modal::ModalOptions o;
  o.force_sparse = true;
  const auto b = modal::ComputeModes(s, 12, o);
  const auto chosen = PlaceStations(b, 6, Criterion::kConditioning);
  const double got = ConditionOf(StationRows(b, chosen).leftCols(6)).sigma_min;
  std::mt19937 rng(99);
  std::uniform_int_distribution<int> pick(1, 5000);
  for (int t = 0; t < 2000; ++t) {
    std::vector<int> st;
    while (st.size() < 6) {
      const int c = pick(rng);
      if (std::find(st.begin(), st.end(), c) == st.end()) st.push_back(c);
    }
    EXPECT_GE(got, ConditionOf(StationRows(b, st).leftCols(6)).sigma_min);
  }
}

// The exchange search as it was before its bound (every candidate's SVD): the conditioning
// placement must choose exactly the same stations, the bound only skips candidates that cannot
// be taken.
std::vector<int> ExchangeWithoutBound(const modal::ModalBasis& basis, Eigen::Index n) {
  const Eigen::MatrixXd phi_i = basis.phi.leftCols(n);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(phi_i.transpose());
  std::vector<int> chosen;
  for (Eigen::Index i = 0; i < n; ++i) chosen.push_back(qr.colsPermutation().indices()(i) + 1);
  const Eigen::VectorXd norms = phi_i.rowwise().norm();
  std::vector<int> candidates(static_cast<size_t>(norms.size()));
  std::iota(candidates.begin(), candidates.end(), 1);
  const size_t keep = std::min<size_t>(candidates.size(), 400);
  std::partial_sort(candidates.begin(), candidates.begin() + static_cast<long>(keep),
                    candidates.end(), [&](int a, int b) { return norms(a - 1) > norms(b - 1); });
  candidates.resize(keep);
  const auto sigma_min = [&](const std::vector<int>& st) {
    Eigen::MatrixXd t(n, n);
    for (Eigen::Index i = 0; i < n; ++i) t.row(i) = basis.phi.row(st[size_t(i)] - 1).head(n);
    return ConditionOf(t).sigma_min;
  };
  double best = sigma_min(chosen);
  for (int pass = 0; pass < 20; ++pass) {
    bool improved = false;
    for (size_t slot = 0; slot < chosen.size(); ++slot) {
      for (int c : candidates) {
        if (std::find(chosen.begin(), chosen.end(), c) != chosen.end()) continue;
        std::vector<int> trial = chosen;
        trial[slot] = c;
        const double s = sigma_min(trial);
        if (s > best * (1.0 + 1e-12)) {
          best = s;
          chosen = trial;
          improved = true;
        }
      }
    }
    if (!improved) break;
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

TEST(Location, ConditioningBoundChoosesWhatTheFullSearchChooses) {
  // The exchange skips a trial's SVD by two bounds (a Rayleigh quotient, then the secular
  // function of the rank-one update of the Gram matrix); neither may change a choice. Random
  // bases (Gaussian rows, some rows repeated so that trials tie exactly) and chain modes.
  for (const unsigned seed : {1u, 2u, 3u}) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    modal::ModalBasis basis;
    basis.phi.resize(500, 16);
    for (Eigen::Index i = 0; i < basis.phi.rows(); ++i) {
      for (Eigen::Index j = 0; j < basis.phi.cols(); ++j) basis.phi(i, j) = g(rng);
    }
    for (Eigen::Index i = 0; i < 40; ++i) basis.phi.row(2 * i + 1) = basis.phi.row(2 * i);
    basis.omega_rad_s = Eigen::VectorXd::LinSpaced(16, 1.0, 16.0);
    for (const Eigen::Index n : {2, 5, 8, 12}) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed << ", n = " << n);
      EXPECT_EQ(PlaceStations(basis, n, Criterion::kConditioning), ExchangeWithoutBound(basis, n));
    }
  }
  for (const Eigen::Index big_n : {60, 300, 900}) {
    model::Structure s = model::MakeChain({big_n, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFree});
    std::mt19937 rng(static_cast<unsigned>(big_n));
    std::uniform_real_distribution<double> u(0.5, 2.0);
    for (Eigen::Index i = 0; i < big_n; ++i) s.mass.coeffRef(i, i) = u(rng);
    const auto basis = modal::ComputeModes(s, 16);
    for (const Eigen::Index n : {1, 3, 8, 12}) {
      SCOPED_TRACE(::testing::Message() << "N = " << big_n << ", n = " << n);
      EXPECT_EQ(PlaceStations(basis, n, Criterion::kConditioning), ExchangeWithoutBound(basis, n));
    }
  }
}

}  // namespace
}  // namespace dofc::design
