#include "design/gain_synthesis.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "model/chain.hpp"
#include "model/input_error.hpp"

namespace dofc::design {
namespace {

using ::testing::HasSubstr;

modal::ModalBasis Basis(const Eigen::MatrixXd& phi) {
  modal::ModalBasis b;
  b.phi = phi;
  b.omega_rad_s = Eigen::VectorXd::LinSpaced(phi.cols(), 1.0, static_cast<double>(phi.cols()));
  b.complete = phi.rows() == phi.cols();
  return b;
}

std::string ErrorOf(const modal::ModalBasis& b, const std::vector<int>& st, double max_cond) {
  try {
    const auto n = static_cast<Eigen::Index>(st.size());
    SynthesizeGains(b, st, Eigen::VectorXd::Ones(n), Eigen::VectorXd(), max_cond);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(GainSynthesis, PrescribedBlockIsReproduced) {
  // Theta_I^T C1 Theta_I = Lambda* and Theta_I^T C2 Theta_I = Omega-bar (eq. 2.50, 2.52).
  auto s = model::MakeChain({30, {1.0}, {5.0}, model::ChainSpec::Boundary::kFixedFree});
  const modal::ModalBasis b = modal::ComputeModes(s, 30);
  const std::vector<int> st{4, 11, 19, 30};
  const Eigen::Vector4d lam(0.1, 0.2, 0.05, 0.3);
  const Eigen::Vector4d om(1.0, 2.0, 3.0, 4.0);
  const Gains g = SynthesizeGains(b, st, lam, om, 1e8);
  const Eigen::MatrixXd th = StationRows(b, st).leftCols(4);
  EXPECT_LT((th.transpose() * g.rate * th - Eigen::MatrixXd(lam.asDiagonal())).norm(), 1e-12);
  EXPECT_LT((th.transpose() * g.displacement * th - Eigen::MatrixXd(om.asDiagonal())).norm(),
            1e-11);
  EXPECT_EQ((g.rate - g.rate.transpose()).norm(), 0.0);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(g.rate).eigenvalues()(0), 0.0);
}

TEST(GainSynthesis, DisplacementGainZeroWhenNotPrescribed) {
  const Eigen::MatrixXd phi = Eigen::MatrixXd::Identity(3, 3);
  const Gains g = SynthesizeGains(Basis(phi), {1, 2}, Eigen::Vector2d(1, 2), Eigen::VectorXd(), 1e8);
  EXPECT_EQ(g.displacement.norm(), 0.0);
  EXPECT_DOUBLE_EQ(g.rate(1, 1), 2.0);
}

TEST(GainSynthesis, SingularThetaNamesTheUnseenMode) {
  // Mode 2 has nodes at stations 2 and 3.
  Eigen::MatrixXd phi(4, 4);
  phi << 1, 1, 1, 1,  //
      1, 0, 2, 1,     //
      2, 0, 1, 3,     //
      1, 2, 3, 4;
  EXPECT_THAT(ErrorOf(Basis(phi), {2, 3}, 1e8),
              HasSubstr("Design: Theta_I = S Phi_I is singular"));
  EXPECT_THAT(ErrorOf(Basis(phi), {2, 3}, 1e8),
              HasSubstr("stations {2,3} cannot see mode 2 (|Phi| <= 0 at those stations)"));
  EXPECT_THAT(ErrorOf(Basis(phi), {2, 3}, 1e8), HasSubstr("--place 2 --criterion conditioning"));
}

TEST(GainSynthesis, ProportionalShapesCannotBeToldApart) {
  // At stations 1 and 2, modes 1 and 2 have the same shape (1, 2) and (2, 4).
  Eigen::MatrixXd phi(3, 3);
  phi << 1, 2, 0,  //
      2, 4, 1,     //
      3, -1, 1;
  EXPECT_THAT(ErrorOf(Basis(phi), {1, 2}, 1e8),
              HasSubstr("stations {1,2} cannot tell mode 1 from mode 2"));
}

TEST(GainSynthesis, IllConditionedThetaIsRefusedWithTheNumbers) {
  Eigen::MatrixXd phi(3, 3);
  phi << 1, 1, 0,  //
      1, 1.0 + 1e-6, 0,  //
      0, 0, 1;
  const std::string e = ErrorOf(Basis(phi), {1, 2}, 1e5);
  EXPECT_THAT(e, HasSubstr("is ill-conditioned (condition number 4e+06, limit 1e+05)"));
  EXPECT_EQ(ErrorOf(Basis(phi), {1, 2}, 1e7), "");
}

TEST(GainSynthesis, InvariantToStationOrder) {
  // Listing the stations in another order permutes C1 the same way (Ex. 2.3 prints 1, 4, 9, 10).
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  Eigen::MatrixXd phi(6, 6);
  for (Eigen::Index i = 0; i < phi.size(); ++i) phi.data()[i] = g(rng);
  const Eigen::Vector3d lam(1, 2, 3);
  const Gains a = SynthesizeGains(Basis(phi), {1, 4, 6}, lam, Eigen::VectorXd(), 1e8);
  const Gains b = SynthesizeGains(Basis(phi), {6, 1, 4}, lam, Eigen::VectorXd(), 1e8);
  Eigen::Matrix3d p;
  p << 0, 0, 1, 1, 0, 0, 0, 1, 0;  // b's order (6, 1, 4) from a's (1, 4, 6)
  EXPECT_LT((p * a.rate * p.transpose() - b.rate).norm(), 1e-10);
}

}  // namespace
}  // namespace dofc::design
