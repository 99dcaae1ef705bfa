// Per-term loop delays: the time-domain law (DelayedDofcLaw) against the existing uniform-delay
// loop (SimulateSampledLoop), and against its own one-step matrix (DelayedLoopMatrix), which is
// built independently (a history of outputs instead of a history of commands).
#include "sim/delayed_loop.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "model/chain.hpp"

namespace dofc::sim {
namespace {

using model::ChainSpec;

struct Chain {
  model::Structure s;
  modal::ModalBasis basis;
  std::vector<int> stations{2, 5, 9};
  Eigen::MatrixXd c1, c2;
  Chain() {
    s = model::MakeChain({10, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
    s.damping_model.kind = model::DampingModel::Kind::kModal;
    s.damping_model.ratios = {0.005};
    basis = modal::ComputeModes(s, 10);
    c1.resize(3, 3);
    c1 << 0.6, 0.2, 0.1, 0.2, 0.5, 0.15, 0.1, 0.15, 0.7;  // symmetric positive definite
    c2 = 0.3 * c1;
  }
  DiscretePlant Plant() const {
    DiscretePlant p(BuildPlant(s, basis, stations, {}), 0.01);
    Eigen::VectorXd x0 = Eigen::VectorXd::Zero(p.state().size());
    x0(0) = 1.0;
    x0(1) = 0.3;
    p.Reset(x0);
    return p;
  }
};

// Runs the law on the plant for `steps`; the states, column per step.
Eigen::MatrixXd RunLaw(DiscretePlant p, DelayedDofcLaw law, Eigen::Index steps) {
  const Eigen::Index n = p.pairs();
  Eigen::MatrixXd x(p.state().size(), steps + 1);
  Eigen::VectorXd rate(n), disp(n), u(n);
  for (Eigen::Index k = 0; k < steps; ++k) {
    x.col(k) = p.state();
    p.Outputs(rate, disp);
    law.Command(rate, disp, u);
    p.Step(u);
  }
  x.col(steps) = p.state();
  return x;
}

TEST(DelayedDofcLaw, UniformDelayEqualsTheCommandDelayLoop) {
  Chain c;
  for (int d : {0, 1, 4}) {
    const Eigen::MatrixXi delays = Eigen::MatrixXi::Constant(3, 3, d);
    const Eigen::MatrixXd x = RunLaw(c.Plant(), DelayedDofcLaw(c.c1, c.c2, delays, 100), 400);
    const LoopRun ref = SimulateSampledLoop(c.Plant(), c.c1, c.c2, 400, d);
    EXPECT_LT((x - ref.states).cwiseAbs().maxCoeff(), 1e-13) << "d = " << d;
  }
}

TEST(DelayedDofcLaw, MixedDelaysFollowTheirOneStepMatrix) {
  Chain c;
  Eigen::MatrixXi delays(3, 3);
  delays << 1, 3, 2, 2, 0, 4, 3, 1, 2;
  const int steps = 300;
  const Eigen::MatrixXd x = RunLaw(c.Plant(), DelayedDofcLaw(c.c1, c.c2, delays, 100), steps);
  // The matrix propagates [x, z_{k-1} .. z_{k-4}] from a zero history: the terms whose data do
  // not exist yet contribute nothing, as in the law.
  const DiscretePlant p = c.Plant();
  const Eigen::MatrixXd f = DelayedLoopMatrix(p, c.c1, c.c2, delays, 100);
  const Eigen::Index dim = p.state().size();
  ASSERT_EQ(f.rows(), dim + 4 * 2 * 3);
  Eigen::VectorXd big = Eigen::VectorXd::Zero(f.rows());
  big.head(dim) = p.state();
  double worst = 0.0;
  for (int k = 0; k <= steps; ++k) {
    worst = std::max(worst, (big.head(dim) - x.col(k)).cwiseAbs().maxCoeff());
    big = f * big;
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(DelayedDofcLaw, TermsOlderThanTheAgeLimitAreLeftOut) {
  Chain c;
  Eigen::MatrixXi delays = Eigen::MatrixXi::Constant(3, 3, 5);
  // Age limit 4 < 5: every term left out, so the loop is open.
  const Eigen::MatrixXd x = RunLaw(c.Plant(), DelayedDofcLaw(c.c1, c.c2, delays, 4), 100);
  const LoopRun open =
      SimulateSampledLoop(c.Plant(), Eigen::MatrixXd::Zero(3, 3), Eigen::MatrixXd::Zero(3, 3),
                          100, 0);
  EXPECT_LT((x - open.states).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(DelayedDofcLaw, RefusesBadShapes) {
  Chain c;
  EXPECT_THAT([&] { DelayedDofcLaw(c.c1, c.c2, Eigen::MatrixXi::Zero(2, 2), 10); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("delays 2x2; expected all n x n")));
  EXPECT_THAT([&] { DelayedDofcLaw(c.c1, c.c2, Eigen::MatrixXi::Constant(3, 3, -1), 10); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("delay -1")));
}

}  // namespace
}  // namespace dofc::sim
