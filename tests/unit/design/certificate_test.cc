#include "design/certificate.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "design/closed_loop.hpp"
#include "model/chain.hpp"

namespace dofc::design {
namespace {

using model::ChainSpec;

model::Structure Chain(Eigen::Index n, ChainSpec::Boundary b, double xi) {
  auto s = model::MakeChain({n, {1.0}, {10.0}, b});
  if (xi > 0) {
    s.damping_model.kind = model::DampingModel::Kind::kModal;
    s.damping_model.ratios = {xi};
  }
  return s;
}

const Condition& Find(const Certificate& c, const std::string& prefix) {
  for (const auto& x : c.conditions) {
    if (x.name.rfind(prefix, 0) == 0) return x;
  }
  throw std::runtime_error("no condition " + prefix);
}

TEST(Certificate, DenseValuesAreThePhysicalEigenvalues) {
  const auto s = Chain(10, ChainSpec::Boundary::kFixedFixed, 0.005);
  const auto b = modal::ComputeModes(s, 10);
  const Gains g = SynthesizeGains(b, {2, 9}, Eigen::Vector2d(0.09, 0.089), Eigen::VectorXd(), 1e8);
  const Certificate c = CheckCertificate(s, b, {2, 9}, g, -1.0);
  EXPECT_TRUE(c.theorem_2_1);
  EXPECT_TRUE(c.stable);
  // K + B2 = K (C2 = 0): its smallest eigenvalue is 20 - 20 cos(pi / 11).
  EXPECT_NEAR(Find(c, "K + B2").value, 20.0 - 20.0 * std::cos(M_PI / 11.0), 1e-12);
  EXPECT_EQ(Find(c, "K + B2").decided_by,
            "smallest eigenvalue of K + B2; tolerance 1e-10 x its largest entry 20");
  EXPECT_DOUBLE_EQ(Find(c, "K + B2").threshold, 20.0 * 1e-10);
  EXPECT_EQ(Find(c, "B2").decided_by, "C = 0 (no such feedback)");
  EXPECT_NEAR(Find(c, "B1").value, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(g.rate)
                                       .eigenvalues()(0), 1e-14);
  EXPECT_EQ(Find(c, "B2").value, 0.0);
}

TEST(Certificate, ComparisonAgreesWithTheNumbers) {
  // The case: a positive eigenvalue under the tolerance fails, and says so with "<=".
  Condition d;
  d.name = "D + B1 > 0";
  d.value = 0.00527284;
  d.threshold = 0.633;
  d.holds = false;
  EXPECT_EQ(d.Comparison(), "0.00527284 <= 0.633");
  d.value = 0.9;
  d.holds = true;
  EXPECT_EQ(d.Comparison(), "0.9 > 0.633");
  Condition psd;
  psd.value = 0.0;
  psd.threshold = 0.0;
  psd.inclusive = true;
  psd.holds = true;
  EXPECT_EQ(psd.Comparison(), "0 >= 0");
  psd.holds = false;  // e.g. not symmetric: the number passes, the reason says why not
  EXPECT_EQ(psd.Comparison(), "0 (but see the reason)");
}

TEST(Certificate, IndefiniteGainFails) {
  const auto s = Chain(10, ChainSpec::Boundary::kFixedFixed, 0.005);
  const auto b = modal::ComputeModes(s, 10);
  Gains g = SynthesizeGains(b, {2, 9}, Eigen::Vector2d(0.09, 0.089), Eigen::VectorXd(), 1e8);
  g.rate(0, 1) = g.rate(1, 0) = 2.0;  // no longer positive semidefinite
  const Certificate c = CheckCertificate(s, b, {2, 9}, g, -1.0);
  EXPECT_FALSE(Find(c, "B1").holds);
  EXPECT_LT(Find(c, "B1").value, 0.0);
  EXPECT_FALSE(c.stable);
}

TEST(Certificate, SparseDecisionAgreesWithDense) {
  // The same 600-DOF structure (above the exact-eigenvalue limit) through the modal argument
  // with a complete dense basis and with 14 sparse modes: same verdicts.
  const auto s = Chain(600, ChainSpec::Boundary::kFixedFree, 0.01);
  const auto dense = modal::ComputeModes(s, 600);
  modal::ModalOptions o;
  o.force_sparse = true;
  const auto sparse = modal::ComputeModes(s, 14, o);
  const std::vector<int> st{100, 450, 600};
  const Eigen::Vector3d lam(0.01, 0.02, 0.03);
  for (const auto* b : {&dense, &sparse}) {
    const Gains g = SynthesizeGains(*b, st, lam, lam, 1e8);
    const Certificate c = CheckCertificate(s, *b, st, g, std::nan(""));
    EXPECT_TRUE(c.theorem_2_1) << c.basis;
    EXPECT_THAT(c.basis, ::testing::HasSubstr("modal coordinates"));
    EXPECT_NEAR(Find(c, "K + B2").value, std::pow(b->omega_rad_s(0), 2), 1e-12);
  }
}

TEST(Certificate, UndampedSparseCannotBeCertified) {
  // D = 0 and N > n: D + B1 = S^T C1 S has rank n < N, so Theorem 2.1 fails, and with modes
  // missing no eigenvalue test can stand in.
  const auto s = Chain(300, ChainSpec::Boundary::kFixedFixed, 0.0);
  modal::ModalOptions o;
  o.force_sparse = true;
  const auto b = modal::ComputeModes(s, 12, o);
  const Gains g = SynthesizeGains(b, {50, 200}, Eigen::Vector2d(0.1, 0.1), Eigen::VectorXd(), 1e8);
  const Certificate c = CheckCertificate(s, b, {50, 200}, g, std::nan(""));
  EXPECT_FALSE(Find(c, "D + B1").holds);
  EXPECT_THAT(Find(c, "D + B1").decided_by, ::testing::HasSubstr("singular"));
  EXPECT_FALSE(c.stable);
}

TEST(Certificate, RigidModeNeedsDisplacementFeedback) {
  // Free-free chain: K is singular; without C2 the rigid-body mode is not held, K + B2 is not
  // positive definite (decided on the rigid mode), with C2 it is.
  const auto s = Chain(800, ChainSpec::Boundary::kFreeFree, 0.01);
  modal::ModalOptions o;
  o.force_sparse = true;
  const auto b = modal::ComputeModes(s, 8, o);
  ASSERT_EQ(b.rigid_modes, 1);
  const Gains none = SynthesizeGains(b, {1, 800}, Eigen::Vector2d(0.1, 0.1), Eigen::VectorXd(), 1e8);
  const Certificate c0 = CheckCertificate(s, b, {1, 800}, none, std::nan(""));
  EXPECT_FALSE(Find(c0, "K + B2").holds);
  // With modal damping the rigid mode has zero damping too: D + B1 is decided on it.
  EXPECT_THAT(Find(c0, "D + B1").decided_by, ::testing::HasSubstr("on the 1 modes with zero"));
  const Gains with = SynthesizeGains(b, {1, 800}, Eigen::Vector2d(0.1, 0.1),
                                     Eigen::Vector2d(0.25, 0.25), 1e8);
  const Certificate c1 = CheckCertificate(s, b, {1, 800}, with, std::nan(""));
  EXPECT_TRUE(Find(c1, "K + B2").holds);
  EXPECT_GT(Find(c1, "K + B2").value, 0.0);
  EXPECT_TRUE(c1.theorem_2_1);
}

}  // namespace
}  // namespace dofc::design
