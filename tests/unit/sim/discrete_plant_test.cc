#include "sim/discrete_plant.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "model/chain.hpp"
#include "sim/pole_identification.hpp"

namespace dofc::sim {
namespace {

using model::ChainSpec;

struct Ex21 {
  model::Structure s;
  modal::ModalBasis basis;
  std::vector<int> stations{2, 9};
  Eigen::MatrixXd c1, c2;
  Ex21() {
    s = model::MakeChain({10, {1.0}, {10.0}, ChainSpec::Boundary::kFixedFixed});
    s.damping_model.kind = model::DampingModel::Kind::kModal;
    s.damping_model.ratios = {0.005};
    basis = modal::ComputeModes(s, 10);
    c1.resize(2, 2);
    c1 << 0.571464, 0.275364, 0.275364, 0.571464;  // eq. 2.64 as designed
    c2 = Eigen::MatrixXd::Zero(2, 2);
  }
};

TEST(DiscretePlant, SingleOscillatorMatchesClosedForm) {
  // One mass 2 kg, spring 8 N/m (w = 2 rad/s), force at the mass: ZOH in closed form.
  model::Structure s = model::MakeChain({1, {2.0}, {8.0}, ChainSpec::Boundary::kFixedFree});
  const auto b = modal::ComputeModes(s, 1);
  const DiscretePlant p(BuildPlant(s, b, {1}, {}), 0.1);
  const double w = 2.0, t = 0.1, phi = b.phi(0, 0);  // phi = 1 / sqrt(2)
  EXPECT_NEAR(p.ad()(0, 0), std::cos(w * t), 1e-14);
  EXPECT_NEAR(p.ad()(0, 1), std::sin(w * t) / w, 1e-14);
  EXPECT_NEAR(p.ad()(1, 0), -w * std::sin(w * t), 1e-14);
  EXPECT_NEAR(p.bd()(0, 0), phi * (1 - std::cos(w * t)) / (w * w), 1e-14);
  EXPECT_NEAR(p.bd()(1, 0), phi * std::sin(w * t) / w, 1e-14);
}

TEST(DiscretePlant, UncoupledModesStepWithTheSparseAdLikeTheDenseProduct) {
  // Modal damping, no pair masses: every mode is its own 2 x 2 block of Ad, exactly.
  Ex21 ex;
  DiscretePlant sparse(BuildPlant(ex.s, ex.basis, ex.stations, {}), 0.01);
  ASSERT_TRUE(sparse.sparse_ad());
  const Eigen::Index dim = sparse.continuous().dim();
  EXPECT_EQ((sparse.ad().array() != 0.0).count(), 2 * dim);
  // Pair masses couple the modes: Ad is dense and the dense product is used.
  PlantOptions masses;
  masses.pair_mass_kg = 0.1;
  EXPECT_FALSE(DiscretePlant(BuildPlant(ex.s, ex.basis, ex.stations, masses), 0.01).sparse_ad());
  // The same steps as Ad x + Bd u with the dense matrices.
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(dim, -1.0, 1.0);
  sparse.Reset(x);
  Eigen::VectorXd u(2);
  for (int k = 0; k < 50; ++k) {
    u << std::sin(0.1 * k), -0.5;
    sparse.Step(u);
    x = (sparse.ad() * x + sparse.bd() * u).eval();
    ASSERT_LE((sparse.state() - x).cwiseAbs().maxCoeff(), 1e-15 * (1.0 + x.norm())) << k;
  }
}

TEST(DiscretePlant, SaturationClipsAndCounts) {
  Ex21 e;
  DiscretePlant p(BuildPlant(e.s, e.basis, e.stations, {}), 0.01, 0.5);
  EXPECT_EQ(p.Step(Eigen::Vector2d(2.0, -0.1)), 1);
  EXPECT_DOUBLE_EQ(p.last_force()(0), 0.5);
  EXPECT_DOUBLE_EQ(p.last_force()(1), -0.1);
}

TEST(DiscretePlant, SampledLoopConvergesToTheContinuousLoop) {
  // As T -> 0 the sampled loop's poles approach those of M y'' + (D + B1) y' + K y = 0.
  Ex21 e;
  const PlantStateSpace plant = BuildPlant(e.s, e.basis, e.stations, {});
  const Eigen::MatrixXd cont = plant.a - plant.b * (e.c1 * plant.c_rate);
  Eigen::EigenSolver<Eigen::MatrixXd> eig(cont, false);
  double prev = INFINITY;
  for (double t : {0.1, 0.01, 0.001}) {
    const DiscretePlant p(plant, t);
    const auto poles = DiscreteToContinuousPoles(SampledLoopMatrix(p, e.c1, e.c2, 0), t);
    double worst = 0.0;
    for (Eigen::Index i = 0; i < cont.rows(); ++i) {
      const std::complex<double> s = eig.eigenvalues()(i);
      if (s.imag() <= 0) continue;
      Pole target;
      target.s = s;
      worst = std::max(worst, std::abs(NearestPole(poles, target).s - s) / std::abs(s));
    }
    EXPECT_LT(worst, prev) << "T = " << t;
    prev = worst;
  }
  EXPECT_LT(prev, 1e-3);
}

TEST(DiscretePlant, DelayedLoopMatrixMatchesSimulation) {
  Ex21 e;
  const DiscretePlant p(BuildPlant(e.s, e.basis, e.stations, {}), 0.05);
  const Eigen::VectorXd x0 = InitialModalState(p.continuous(), e.basis.omega_rad_s, {}, {}, true);
  for (int d : {0, 1, 3}) {
    DiscretePlant run = p;
    run.Reset(x0);
    const LoopRun sim = SimulateSampledLoop(run, e.c1, e.c2, 200, d);
    const Eigen::MatrixXd f = SampledLoopMatrix(p, e.c1, e.c2, d);
    Eigen::VectorXd xi = Eigen::VectorXd::Zero(f.rows());
    xi.head(x0.size()) = x0;
    for (int k = 0; k < 200; ++k) xi = f * xi;
    EXPECT_LT((xi.head(x0.size()) - sim.states.col(200)).norm(), 1e-12 * x0.norm()) << "d " << d;
  }
}

TEST(DiscretePlant, IdentifiedPolesOfAFreeResponseAreTheLoopPoles) {
  Ex21 e;
  const DiscretePlant p(BuildPlant(e.s, e.basis, e.stations, {}), 0.01);
  DiscretePlant run = p;
  run.Reset(InitialModalState(p.continuous(), e.basis.omega_rad_s, {}, {}, true));
  const LoopRun sim = SimulateSampledLoop(run, e.c1, e.c2, 3000);
  const auto measured = IdentifyPoles(sim.states, 0.01);
  const auto predicted = DiscreteToContinuousPoles(SampledLoopMatrix(p, e.c1, e.c2, 0), 0.01);
  ASSERT_EQ(predicted.size(), 10u);
  for (const auto& t : predicted) {
    const Pole m = NearestPole(measured, t);
    EXPECT_NEAR(m.damping_ratio, t.damping_ratio, 1e-6);
    EXPECT_NEAR(m.frequency_rad_s, t.frequency_rad_s, 1e-6);
  }
  // Thesis Fig. 2.2: the total energy decays; the prescribed 5.5 % and 3 % show in the poles.
  const double e0 = ModalEnergy(e.basis.omega_rad_s, sim.states.col(0));
  const double e30 = ModalEnergy(e.basis.omega_rad_s, sim.states.col(3000));
  EXPECT_LT(e30, 0.05 * e0);
  EXPECT_NEAR(predicted[0].damping_ratio, 0.055, 1e-3);
  EXPECT_NEAR(predicted[1].damping_ratio, 0.030, 1e-3);
}

TEST(DiscretePlant, ThesisStepInitialState) {
  Ex21 e;
  const PlantStateSpace plant = BuildPlant(e.s, e.basis, e.stations, {});
  const Eigen::VectorXd x = InitialModalState(plant, e.basis.omega_rad_s, {}, {}, true);
  for (int i = 0; i < 10; ++i) {
    EXPECT_NEAR(x(i), std::pow(e.basis.omega_rad_s(0) / e.basis.omega_rad_s(i), 2), 1e-15);
  }
  EXPECT_EQ(x.tail(10).norm(), 0.0);
  const Eigen::VectorXd y = InitialModalState(plant, e.basis.omega_rad_s, {1.0, 0.3}, {0.1}, false);
  EXPECT_EQ(y(0), 1.0);
  EXPECT_EQ(y(1), 0.3);
  EXPECT_EQ(y(2), 0.0);
  EXPECT_EQ(y(10), 0.1);
}

}  // namespace
}  // namespace dofc::sim
