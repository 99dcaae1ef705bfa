// Physical initial conditions (issue 18): a displacement, velocity or static load at a DOF is
// mapped onto the modal state, and the physical field comes back from it through the mode
// shapes (mass-normalised, largest |entry| of each positive).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "model/chain.hpp"
#include "model/input_error.hpp"
#include "sim/discrete_plant.hpp"

namespace dofc::sim {
namespace {

using model::ChainSpec;

// A 12-mass chain, unequal masses and springs, so the mass matrix matters.
model::Structure Chain(ChainSpec::Boundary boundary) {
  ChainSpec spec;
  spec.dof = 12;
  spec.boundary = boundary;
  for (int i = 0; i < 12; ++i) spec.masses.push_back(1.0 + 0.1 * i);
  const int springs = boundary == ChainSpec::Boundary::kFixedFixed  ? 13
                      : boundary == ChainSpec::Boundary::kFixedFree ? 12
                                                                    : 11;
  for (int i = 0; i < springs; ++i) spec.springs.push_back(10.0 + i);
  model::Structure s = model::MakeChain(spec);
  s.damping_model.kind = model::DampingModel::Kind::kModal;
  s.damping_model.ratios = {0.01};
  return s;
}

TEST(PhysicalInitial, ModeShapeConventionIsMassNormalisedWithTheLargestEntryPositive) {
  const model::Structure s = Chain(ChainSpec::Boundary::kFixedFree);
  const modal::ModalBasis b = modal::ComputeModes(s, 12);
  const Eigen::MatrixXd m = Eigen::MatrixXd(s.mass);
  EXPECT_LT((b.phi.transpose() * m * b.phi - Eigen::MatrixXd::Identity(12, 12)).norm(), 1e-10);
  for (Eigen::Index j = 0; j < 12; ++j) {
    Eigen::Index at = 0;
    b.phi.col(j).cwiseAbs().maxCoeff(&at);
    EXPECT_GT(b.phi(at, j), 0.0) << "mode " << j + 1;
  }
}

TEST(PhysicalInitial, DisplacementAtOneDofComesBackFromTheModalState) {
  const model::Structure s = Chain(ChainSpec::Boundary::kFixedFree);
  const modal::ModalBasis b = modal::ComputeModes(s, 12);
  const std::vector<int> stations{4, 12};
  for (double pair_mass : {0.0, 0.5}) {
    PlantOptions o;
    o.pair_mass_kg = pair_mass;
    const PlantStateSpace plant = BuildPlant(s, b, stations, o);
    PhysicalInitial init;
    init.displacement = {{12, 0.01}};  // the tip displaced by 1 cm
    init.velocity = {{5, -0.2}};
    const Eigen::VectorXd x =
        InitialPlantState(plant, s, b, stations, pair_mass, {}, {}, false, init);
    // Every mode is in the plant: Phi q is the displacement exactly, Phi q' the velocity.
    Eigen::VectorXd u = Eigen::VectorXd::Zero(12), v = Eigen::VectorXd::Zero(12);
    u(11) = 0.01;
    v(4) = -0.2;
    EXPECT_LT((PhysicalDisplacement(b, plant, x) - u).cwiseAbs().maxCoeff(), 1e-12)
        << "pair mass " << pair_mass;
    EXPECT_LT((b.phi * x.segment(12, 12) - v).cwiseAbs().maxCoeff(), 1e-12);
    if (pair_mass == 0.0) {
      // Against the mode shapes directly: q_i = phi_i^T M u = m_12 phi_i(12) 0.01.
      for (Eigen::Index i = 0; i < 12; ++i) {
        EXPECT_NEAR(x(i), s.mass.coeff(11, 11) * b.phi(11, i) * 0.01, 1e-14) << "mode " << i + 1;
      }
    }
  }
}

TEST(PhysicalInitial, TruncatedBasisGivesTheMassWeightedFit) {
  const model::Structure s = Chain(ChainSpec::Boundary::kFixedFixed);
  const modal::ModalBasis b = modal::ComputeModes(s, 12);
  const PlantStateSpace plant = BuildPlant(s, b, {3, 9}, {}, 4);  // 4 of 12 modes
  PhysicalInitial init;
  init.displacement = {{6, 0.02}, {7, 0.02}};
  const Eigen::VectorXd x = InitialPlantState(plant, s, b, {3, 9}, 0.0, {}, {}, false, init);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(12);
  u(5) = u(6) = 0.02;
  const Eigen::VectorXd fit = PhysicalDisplacement(b, plant, x);
  // The residual u - Phi_4 q is M-orthogonal to the 4 modes kept.
  const Eigen::VectorXd residual = u - fit;
  EXPECT_LT((b.phi.leftCols(4).transpose() * (s.mass * residual)).norm(), 1e-14);
}

TEST(PhysicalInitial, StaticLoadGivesTheStaticDeflection) {
  const model::Structure s = Chain(ChainSpec::Boundary::kFixedFixed);
  const modal::ModalBasis b = modal::ComputeModes(s, 12);
  const PlantStateSpace plant = BuildPlant(s, b, {3, 9}, {});
  PhysicalInitial init;
  init.static_load = {{10, 5.0}};
  const Eigen::VectorXd x = InitialPlantState(plant, s, b, {3, 9}, 0.0, {}, {}, false, init);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(12);
  f(9) = 5.0;
  const Eigen::VectorXd u = Eigen::MatrixXd(s.stiffness).ldlt().solve(f);
  EXPECT_LT((PhysicalDisplacement(b, plant, x) - u).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(x.segment(12, 12).norm(), 0.0);  // released at rest
}

TEST(PhysicalInitial, StaticLoadOnAFreeStructureIsRefused) {
  const model::Structure s = Chain(ChainSpec::Boundary::kFreeFree);
  const modal::ModalBasis b = modal::ComputeModes(s, 12);
  const PlantStateSpace plant = BuildPlant(s, b, {1, 12}, {});
  PhysicalInitial init;
  init.static_load = {{10, 5.0}};
  EXPECT_THROW(InitialPlantState(plant, s, b, {1, 12}, 0.0, {}, {}, false, init),
               model::InputError);
  // A self-balanced pair of loads (zero resultant) has no rigid-body component.
  init.static_load = {{2, 5.0}, {11, -5.0}};
  EXPECT_NO_THROW(InitialPlantState(plant, s, b, {1, 12}, 0.0, {}, {}, false, init));
}

TEST(PhysicalInitial, AddsToTheModalConditions) {
  const model::Structure s = Chain(ChainSpec::Boundary::kFixedFixed);
  const modal::ModalBasis b = modal::ComputeModes(s, 12);
  const PlantStateSpace plant = BuildPlant(s, b, {3, 9}, {});
  PhysicalInitial init;
  init.displacement = {{6, 0.02}};
  const Eigen::VectorXd both = InitialPlantState(plant, s, b, {3, 9}, 0.0, {0.5}, {}, false, init);
  const Eigen::VectorXd alone = InitialPlantState(plant, s, b, {3, 9}, 0.0, {}, {}, false, init);
  EXPECT_NEAR(both(0) - alone(0), 0.5, 1e-15);
  EXPECT_EQ(both.tail(23), alone.tail(23));
}

}  // namespace
}  // namespace dofc::sim
