// The live Newmark plant's modal state, computed from M_s phi kept from the start in blocks of
// rows (on every other step within Prepare's pass), against NewmarkPlant::ModalCoordinates
// (phi^T (M_s y), a sparse product per call).
#include "testbed/live_plant.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "modal/modal_analysis.hpp"
#include "model/chain.hpp"
#include "sim/newmark_plant.hpp"

namespace dofc::nodes {
namespace {

TEST(LivePlant, NewmarkModalStateIsPhiTransposeMassTimesTheState) {
  // 5000 DOF: more than two of ModalStateInto's 2048-row blocks, and a last partial one.
  const Eigen::Index n = 5000, r = 6;
  model::Structure s =
      model::MakeChain({n, {1.0}, {10.0}, model::ChainSpec::Boundary::kFixedFixed});
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  for (Eigen::Index i = 0; i < n; ++i) s.mass.coeffRef(i, i) = u(rng);  // not a uniform M
  s.damping_model.kind = model::DampingModel::Kind::kRayleigh;
  s.damping_model.alpha_per_s = 0.01;
  const modal::ModalBasis basis = modal::ComputeModes(s, r);
  const std::vector<int> stations{700, 2500, 4100};
  const double h = 1e-3;
  auto reference = std::make_unique<sim::NewmarkPlant>(s, stations, sim::NewmarkOptions{}, h);
  Eigen::VectorXd x0(2 * r);
  for (Eigen::Index i = 0; i < 2 * r; ++i) x0(i) = 0.1 * static_cast<double>(i + 1);
  reference->Reset(basis.phi * x0.head(r), basis.phi * x0.tail(r));
  const std::unique_ptr<LivePlant> live = MakeNewmarkPlant(
      std::make_unique<sim::NewmarkPlant>(s, stations, sim::NewmarkOptions{}, h), basis.phi, x0);
  ASSERT_EQ(live->modes(), r);
  Eigen::VectorXd into;
  const Eigen::VectorXd f = Eigen::Vector3d(0.3, -0.2, 0.1);
  for (int k = 0; k < 50; ++k) {
    const Eigen::VectorXd want = reference->ModalCoordinates(basis.phi);
    if (k % 2 == 1) live->Prepare();  // then the modal state comes from Prepare's pass
    live->ModalStateInto(into);
    ASSERT_EQ(into.size(), 2 * r);
    EXPECT_LT((into - want).norm(), 1e-12 * want.norm()) << "step " << k;
    EXPECT_EQ(live->ModalState(), into);  // one arithmetic path for both
    reference->Step(f);
    live->Step(f);
  }
}

}  // namespace
}  // namespace dofc::nodes
