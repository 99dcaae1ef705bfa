// Closed-loop poles in modal coordinates against an independent model built here in physical
// coordinates (thesis eqs. 2.18-2.20, 2.27, 2.36, 2.68): y, y' (+ z1) (+ u, u') states.
#include "design/closed_loop.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <random>

#include "design/certificate.hpp"
#include "design/designer.hpp"
#include "design/low_rank_eigenvectors.hpp"
#include "model/chain.hpp"

namespace dofc::design {
namespace {

using model::ChainSpec;

struct Plant {
  model::Structure s;
  modal::ModalBasis basis;
  std::vector<int> stations{2, 9};
  Gains gains;
};

Plant Ex21(double xi = 0.005) {
  Plant t;
  t.s = model::MakeChain({10, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
  t.s.damping_model.kind = model::DampingModel::Kind::kModal;
  t.s.damping_model.ratios = {xi};
  t.basis = modal::ComputeModes(t.s, 10);
  Eigen::Vector2d lam(2 * 0.05 * t.basis.omega_rad_s(0), 2 * 0.025 * t.basis.omega_rad_s(1));
  Eigen::Vector2d om(0.3, 0.2);
  t.gains = SynthesizeGains(t.basis, t.stations, lam, om, 1e8);
  return t;
}

Eigen::MatrixXd Selector(const std::vector<int>& stations, Eigen::Index n_dof) {
  Eigen::MatrixXd sel = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(stations.size()), n_dof);
  for (size_t i = 0; i < stations.size(); ++i)
    sel(static_cast<Eigen::Index>(i), stations[i] - 1) = 1;
  return sel;
}

// Physical damping matrix of classical modal damping: D = M Phi diag(2 xi w) Phi^T M.
Eigen::MatrixXd PhysicalDamping(const Plant& t) {
  const Eigen::MatrixXd m(t.s.mass);
  const Eigen::MatrixXd& phi = t.basis.phi;
  Eigen::VectorXd d = 2.0 * t.s.damping_model.ratios[0] * t.basis.omega_rad_s;
  return m * phi * d.asDiagonal() * phi.transpose() * m;
}

std::vector<std::complex<double>> Sorted(const Eigen::VectorXcd& ev) {
  std::vector<std::complex<double>> v;
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    if (ev(i).imag() >= -1e-12) v.push_back(ev(i));
  }
  std::sort(v.begin(), v.end(), [](auto a, auto b) {
    return std::abs(a) != std::abs(b) ? std::abs(a) < std::abs(b) : a.real() < b.real();
  });
  return v;
}

std::vector<std::complex<double>> Poles(const ClosedLoop& loop) {
  std::vector<std::complex<double>> v;
  for (const auto& p : loop.poles) v.push_back(p.lambda);
  return v;
}

void ExpectSamePoles(const std::vector<std::complex<double>>& a,
                     const std::vector<std::complex<double>>& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i].real(), b[i].real(), tol) << "pole " << i;
    EXPECT_NEAR(a[i].imag(), b[i].imag(), tol) << "pole " << i;
  }
}

// Independent 2N (+n) (+2n) state matrix in physical coordinates.
Eigen::MatrixXd PhysicalLoop(const Plant& t, const ClosedLoopOptions& o) {
  const Eigen::Index nd = t.s.dof();
  const auto n = static_cast<Eigen::Index>(t.stations.size());
  const Eigen::MatrixXd sel = Selector(t.stations, nd);
  const Eigen::MatrixXd mt = Eigen::MatrixXd(t.s.mass) + o.pair_mass_kg * sel.transpose() * sel;
  const Eigen::MatrixXd mi = mt.inverse();
  const Eigen::MatrixXd k(t.s.stiffness);
  const Eigen::MatrixXd d = PhysicalDamping(t);
  const bool lag = o.sensor_lag_beta_per_s > 0;
  const bool act = o.actuator.enabled();
  const Eigen::Index dim = 2 * nd + (lag ? n : 0) + (act ? 2 * n : 0);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(dim, dim);
  const Eigen::Index y = 0, v = nd, z = 2 * nd, u = 2 * nd + (lag ? n : 0), ud = u + n;
  a.block(y, v, nd, nd).setIdentity();
  a.block(v, y, nd, nd) = -mi * k;
  a.block(v, v, nd, nd) = -mi * d;
  // Command c = -C1 z1 - C2 S y as rows acting on the state.
  Eigen::MatrixXd cmd = Eigen::MatrixXd::Zero(n, dim);
  cmd.block(0, y, n, nd) = -t.gains.displacement * sel;
  if (lag) {
    cmd.block(0, z, n, n) = -t.gains.rate;
    a.block(z, v, n, nd) = o.sensor_lag_beta_per_s * sel;
    a.block(z, z, n, n) = -o.sensor_lag_beta_per_s * Eigen::MatrixXd::Identity(n, n);
  } else {
    cmd.block(0, v, n, nd) = -t.gains.rate * sel;
  }
  if (!act) {
    a.block(v, 0, nd, dim) += mi * sel.transpose() * cmd;
  } else {
    a.block(v, u, nd, n) = mi * sel.transpose();
    a.block(u, ud, n, n).setIdentity();
    a.block(ud, u, n, n) = -o.actuator.beta2_per_s2 * Eigen::MatrixXd::Identity(n, n);
    a.block(ud, ud, n, n) = -o.actuator.beta1_per_s * Eigen::MatrixXd::Identity(n, n);
    a.block(ud, 0, n, dim) += o.actuator.beta2_per_s2 * cmd;
  }
  return a;
}

TEST(ClosedLoop, IdealMatchesPhysicalModel) {
  const Plant t = Ex21();
  const ClosedLoop loop = AnalyseClosedLoop(t.s, t.basis, t.stations, t.gains, {});
  EXPECT_FALSE(loop.reduced);
  EXPECT_EQ(loop.states, 20);
  ExpectSamePoles(Poles(loop), Sorted(PhysicalLoop(t, {}).eigenvalues()), 1e-10);
  EXPECT_LT(loop.max_real_part, 0.0);
}

TEST(ClosedLoop, PairMassMatchesEq268) {
  const Plant t = Ex21();
  for (double m : {0.1, 1.0}) {
    ClosedLoopOptions o;
    o.pair_mass_kg = m;
    const ClosedLoop loop = AnalyseClosedLoop(t.s, t.basis, t.stations, t.gains, o);
    ExpectSamePoles(Poles(loop), Sorted(PhysicalLoop(t, o).eigenvalues()), 1e-10);
  }
}

TEST(ClosedLoop, SensorLagMatchesPhysicalModelAndStaysStable) {
  const Plant t = Ex21();
  for (double beta : {0.5, 5.0, 50.0}) {
    ClosedLoopOptions o;
    o.sensor_lag_beta_per_s = beta;
    const ClosedLoop loop = AnalyseClosedLoop(t.s, t.basis, t.stations, t.gains, o);
    EXPECT_EQ(loop.states, 22);
    ExpectSamePoles(Poles(loop), Sorted(PhysicalLoop(t, o).eigenvalues()), 1e-9);
    EXPECT_LT(loop.max_real_part, 0.0) << "Theorem 2.3, beta " << beta;
  }
}

TEST(ClosedLoop, UncompensatedActuatorMatchesPhysicalModel) {
  const Plant t = Ex21();
  ClosedLoopOptions o;
  o.actuator = {2.0 * 0.7 * 30.0, 900.0, false};  // 30 rad/s, 70 % damping
  const ClosedLoop loop = AnalyseClosedLoop(t.s, t.basis, t.stations, t.gains, o);
  ExpectSamePoles(Poles(loop), Sorted(PhysicalLoop(t, o).eigenvalues()), 1e-8);
}

TEST(ClosedLoop, CompensatedActuatorKeepsIdealPolesPlusItsOwn) {
  // Eq. 2.28: with the compensation the loop's poles are the ideal DOFC poles and, n times, the
  // roots of s^2 + beta1 s + beta2.
  const Plant t = Ex21();
  ClosedLoopOptions o;
  o.actuator = {4.0, 100.0, true};
  const ClosedLoop comp = AnalyseClosedLoop(t.s, t.basis, t.stations, t.gains, o);
  std::vector<std::complex<double>> expected =
      Poles(AnalyseClosedLoop(t.s, t.basis, t.stations, t.gains, {}));
  const std::complex<double> act(-2.0, std::sqrt(100.0 - 4.0));
  expected.push_back(act);
  expected.push_back(act);
  std::sort(expected.begin(), expected.end(), [](auto a, auto b) {
    return std::abs(a) != std::abs(b) ? std::abs(a) < std::abs(b) : a.real() < b.real();
  });
  ExpectSamePoles(Poles(comp), expected, 1e-6);
}

TEST(ClosedLoop, ReducedModelConvergesToFull) {
  // A 200-DOF chain: the lowest 30 modes give the controlled poles to 1e-4 of the full 200-mode
  // model (the truncated modes' static flexibility is what is missing), 60 modes do better,
  // and the result says it is reduced.
  auto s = model::MakeChain({200, {1.0}, {100.0}, ChainSpec::Boundary::kFixedFixed});
  s.damping_model.kind = model::DampingModel::Kind::kModal;
  s.damping_model.ratios = {0.01};
  const modal::ModalBasis full = modal::ComputeModes(s, 200);
  const std::vector<int> st{37, 151};
  const Gains g = SynthesizeGains(full, st, Eigen::Vector2d(0.01, 0.02), Eigen::VectorXd(), 1e8);
  const ClosedLoop all = AnalyseClosedLoop(s, full, st, g, {});
  ClosedLoopOptions o;
  o.full_limit = 30;
  const ClosedLoop part = AnalyseClosedLoop(s, full, st, g, o);
  EXPECT_TRUE(part.reduced);
  EXPECT_EQ(part.modes_used, 30);
  EXPECT_THAT(part.model, ::testing::HasSubstr("reduced model: lowest 30 of 200 modes"));
  o.full_limit = 60;
  const ClosedLoop more = AnalyseClosedLoop(s, full, st, g, o);
  for (int i = 0; i < 2; ++i) {
    const double w = all.poles[i].frequency_rad_s;
    const double err30 = std::abs(part.poles[i].frequency_rad_s - w) / w;
    const double err60 = std::abs(more.poles[i].frequency_rad_s - w) / w;
    EXPECT_LT(err30, 1e-4) << "mode " << i + 1;
    EXPECT_LT(err60, err30) << "mode " << i + 1;
    EXPECT_NEAR(part.poles[i].damping_ratio, all.poles[i].damping_ratio, 1e-4);
  }
}

// ---- Issue 19: block splitting + LAPACK dgeev against Eigen's EigenSolver on the whole matrix --

// Sorted poles of both analyses agree to 1e-10 of the largest |lambda|.
void ExpectSameLoop(const ClosedLoop& fast, const ClosedLoop& ref) {
  ASSERT_EQ(fast.poles.size(), ref.poles.size());
  EXPECT_EQ(fast.states, ref.states);
  EXPECT_EQ(fast.reduced, ref.reduced);
  EXPECT_EQ(fast.model, ref.model);
  std::vector<std::complex<double>> a = Poles(fast), b = Poles(ref);
  auto order = [](auto x, auto y) {
    return x.real() != y.real() ? x.real() < y.real() : x.imag() < y.imag();
  };
  std::sort(a.begin(), a.end(), order);
  std::sort(b.begin(), b.end(), order);
  double scale = 0.0;
  for (const auto& x : b) scale = std::max(scale, std::abs(x));
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  EXPECT_LT(worst, 1e-10 * scale);
  EXPECT_NEAR(fast.max_real_part, ref.max_real_part, 1e-10 * scale);
  // The same pole for every structural mode.
  ASSERT_EQ(fast.modes.size(), ref.modes.size());
  for (size_t i = 0; i < fast.modes.size(); ++i) {
    EXPECT_LT(std::abs(fast.modes[i].lambda - ref.modes[i].lambda), 1e-10 * scale) << "mode " << i;
    EXPECT_EQ(fast.modes[i].mode, ref.modes[i].mode);
  }
}

TEST(ClosedLoop, LapackBlocksMatchTheEigenReference) {
  auto s = model::MakeChain({150, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
  s.damping_model.kind = model::DampingModel::Kind::kModal;
  s.damping_model.ratios = {0.005, 0.01, 0.02};
  const modal::ModalBasis basis = modal::ComputeModes(s, 150);
  const std::vector<int> st{17, 50, 101, 133};
  Eigen::Vector4d lam, om;
  for (int i = 0; i < 4; ++i) {
    lam(i) = 2 * 0.05 * basis.omega_rad_s(i);
    om(i) = 0.1 * (i + 1);
  }
  const Gains g = SynthesizeGains(basis, st, lam, om, 1e8);
  Gains zero = g;
  zero.rate.setZero();
  zero.displacement.setZero();
  std::vector<ClosedLoopOptions> variants(5);
  variants[1].pair_mass_kg = 0.2;
  variants[1].sensor_lag_beta_per_s = 50.0;
  variants[2].actuator = {30.0, 900.0, false};
  variants[3].actuator = {30.0, 900.0, true};
  variants[4].pair_mass_kg = 0.2;
  for (size_t v = 0; v < variants.size(); ++v) {
    ClosedLoopOptions ref = variants[v];
    ref.reference_solver = true;
    for (const Gains* gains : std::initializer_list<const Gains*>{&g, &zero}) {
      SCOPED_TRACE(::testing::Message() << "variant " << v << (gains == &zero ? " open" : ""));
      const ClosedLoop fast = AnalyseClosedLoop(s, basis, st, *gains, variants[v]);
      ExpectSameLoop(fast, AnalyseClosedLoop(s, basis, st, *gains, ref));
      // The ideal loop (one 300-state block, the open loop's 2 x 2 blocks plus rank-4 feedback)
      // takes the low-rank eigenvectors; pair masses couple the open loop's modes, a sensor lag
      // or an actuator adds states that couple them: dgeev's own vectors there. The open loop is
      // 2 x 2 blocks, each small enough for dgeev.
      EXPECT_EQ(fast.low_rank_blocks, v == 0 && gains == &g ? 1 : 0);
      // Its eigenvalues: single precision refined by LowRankEigenvalues (rank 4 against 300
      // states pays).
      EXPECT_EQ(fast.low_rank_value_blocks, fast.low_rank_blocks);
    }
  }
}

// LowRankEigenvectors against Eigen's EigenSolver on A0 + U V^T: A0 of seeded random 2 x 2
// blocks (and one 1 x 1 and one 3 x 3), rank 3. Same vectors up to a complex factor, residuals
// at rounding level.
TEST(ClosedLoop, LowRankEigenvectorsAreTheDenseSolversVectors) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<std::vector<int>> blocks{{0}, {1, 2, 3}};
  for (int i = 4; i + 1 < 60; i += 2) blocks.push_back({i, i + 1});
  const Eigen::Index m = 60, n = 3;
  Eigen::MatrixXd a0 = Eigen::MatrixXd::Zero(m, m);
  for (const auto& b : blocks) {
    for (int r : b) {
      for (int c : b) a0(r, c) = g(rng);
    }
  }
  Eigen::MatrixXd u(m, n), vt(n, m);
  for (Eigen::Index i = 0; i < m * n; ++i) {
    u(i) = 0.3 * g(rng);
    vt(i) = 0.3 * g(rng);
  }
  const Eigen::MatrixXd a = a0 + u * vt;
  Eigen::EigenSolver<Eigen::MatrixXd> ref(a);
  const Eigen::VectorXcd values = ref.eigenvalues();
  std::vector<Eigen::Index> wanted;
  for (Eigen::Index i = 0; i < m; ++i) {
    if (values(i).imag() >= 0.0) wanted.push_back(i);
  }
  Eigen::MatrixXcd vectors;
  ASSERT_TRUE(LowRankEigenvectors(a0, blocks, u, vt, values, wanted, a.norm(), vectors));
  ASSERT_EQ(vectors.cols(), static_cast<Eigen::Index>(wanted.size()));
  const Eigen::MatrixXcd ref_vectors = ref.eigenvectors();
  for (size_t k = 0; k < wanted.size(); ++k) {
    const Eigen::VectorXcd x = vectors.col(static_cast<Eigen::Index>(k));
    const Eigen::VectorXcd y = ref_vectors.col(wanted[k]).normalized();
    EXPECT_NEAR(x.norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(y.dot(x)), 1.0, 1e-9) << "eigenvalue " << values(wanted[k]);
    EXPECT_LT((a * x - values(wanted[k]) * x).norm(), kLowRankResidual * a.norm());
  }
  // A repeated eigenvalue: one start vector cannot give two independent vectors; refused.
  Eigen::VectorXcd twice = values;
  twice(wanted[1]) = twice(wanted[0]);
  EXPECT_FALSE(LowRankEigenvectors(a0, blocks, u, vt, twice, wanted, a.norm(), vectors));
  // An eigenvalue that is not one: no vector meets the residual bound; refused.
  Eigen::VectorXcd off = values;
  off(wanted[0]) += std::complex<double>(0.1, 0.0);
  EXPECT_FALSE(LowRankEigenvectors(a0, blocks, u, vt, off, wanted, a.norm(), vectors));
  // A block larger than kLowRankMaxBlock: not the structure it is for; refused.
  std::vector<std::vector<int>> big{{0, 1, 2, 3, 4}};
  for (int i = 5; i < 60; ++i) big.push_back({i});
  EXPECT_FALSE(LowRankEigenvectors(a0, big, u, vt, values, wanted, a.norm(), vectors));
}

// The whole design on the faster paths (LAPACK modes, LAPACK closed loop) against the reference
// paths: same stations, gains to 1e-10, same certificate, poles to 1e-10. On a chain with
// seeded random masses and springs; a uniform chain is mirror-symmetric, so the placement's
// choice between a station set and its mirror image is decided by rounding (either path may
// take either): there the placement's score and the poles agree.
TEST(ClosedLoop, WholeDesignMatchesTheReferencePaths) {
  auto random_chain = [](Eigen::Index n) {
    model::Structure s = model::MakeChain({n, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
    std::mt19937 rng(static_cast<unsigned>(n));
    std::uniform_real_distribution<double> u(0.5, 2.0);
    for (Eigen::Index i = 0; i < n; ++i) s.mass.coeffRef(i, i) = u(rng);
    for (Eigen::Index i = 0; i + 1 < n; ++i) {  // a random extra spring between i and i + 1
      const double k = u(rng);
      s.stiffness.coeffRef(i, i) += k;
      s.stiffness.coeffRef(i + 1, i + 1) += k;
      s.stiffness.coeffRef(i, i + 1) -= k;
      s.stiffness.coeffRef(i + 1, i) -= k;
    }
    return s;
  };
  for (int c = 0; c < 3; ++c) {
    const bool uniform = c == 2;
    const Eigen::Index n = c == 0 ? 120 : 500;
    SCOPED_TRACE(::testing::Message() << "N = " << n << (uniform ? " uniform" : " random"));
    DesignProblem p;
    p.structure = uniform ? model::MakeChain({n, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed})
                          : random_chain(n);
    p.structure.damping_model.kind = model::DampingModel::Kind::kModal;
    p.structure.damping_model.ratios = {0.005};
    p.place = 4;
    p.added_damping = {0.05, 0.05, 0.05, 0.05};
    p.closed_loop.full_limit = 200;
    DesignProblem q = p;
    q.modal.reference_solvers = true;
    q.closed_loop.reference_solver = true;
    const DesignResult fast = RunDesign(p);
    const DesignResult ref = RunDesign(q);
    EXPECT_EQ(fast.certificate.stable, ref.certificate.stable);
    EXPECT_EQ(fast.certificate.theorem_2_1, ref.certificate.theorem_2_1);
    ExpectSameLoop(fast.closed_loop, ref.closed_loop);
    ExpectSameLoop(fast.open_loop, ref.open_loop);
    // The conditioning placement (the one used): same score. (The thesis criterion's row
    // minima over all N modes of a complete basis are rounding-level numbers on every row, so
    // its choice is rounding on either path, and not compared.)
    ASSERT_EQ(fast.placements.size(), 2u);
    ASSERT_EQ(ref.placements[1].criterion, Criterion::kConditioning);
    EXPECT_NEAR(fast.placements[1].sigma_min, ref.placements[1].sigma_min,
                1e-10 * ref.placements[1].sigma_min);
    if (!uniform) {
      EXPECT_EQ(fast.stations, ref.stations);
      const double gscale = ref.gains.rate.cwiseAbs().maxCoeff();
      EXPECT_LT((fast.gains.rate - ref.gains.rate).cwiseAbs().maxCoeff(), 1e-10 * gscale);
    }
  }
}

}  // namespace
}  // namespace dofc::design
