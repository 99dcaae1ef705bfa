// The sampled-data loop with delay: the predicted margin against simulations of the same loop.
#include "design/sampled_data.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "design/design_report.hpp"
#include "scenario/scenario_loader.hpp"

namespace dofc::design {
namespace {

double EnergyAfter(const DesignProblem& p, const DesignResult& r, double rate, int delay,
                   Eigen::Index steps, double* initial) {
  sim::DiscretePlant plant(sim::BuildPlant(p.structure, r.basis, r.stations, {}), 1.0 / rate);
  const Eigen::VectorXd x0 =
      sim::InitialModalState(plant.continuous(), r.basis.omega_rad_s, {}, {}, true);
  plant.Reset(x0);
  const sim::LoopRun run =
      sim::SimulateSampledLoop(plant, r.gains.rate, r.gains.displacement, steps, delay);
  *initial = sim::ModalEnergy(r.basis.omega_rad_s, x0);
  return sim::ModalEnergy(r.basis.omega_rad_s, run.states.col(steps));
}

TEST(SampledData, DelayMarginOfExample21AgreesWithSimulation) {
  const DesignProblem p = scenario::ToDesignProblem(
      scenario::LoadScenario(std::string(DOFC_SOURCE_DIR) + "/deploy/scenarios/ex21.pbtxt"));
  const DesignResult r = RunDesign(p);
  const DelayMargin m = DelayMarginOf(p, r, 100.0, 60);
  ASSERT_GE(m.max_stable_delay_steps, 1);
  ASSERT_FALSE(m.beyond_search);
  const int d = m.max_stable_delay_steps;
  EXPECT_NEAR(m.max_stable_delay_s(), d / 100.0, 1e-15);
  // Without delay the controlled modes keep their design damping (5.5 % and 3 %).
  ASSERT_EQ(m.curve[0].controlled.size(), 2u);
  EXPECT_NEAR(m.curve[0].controlled[0].damping_ratio, 0.055, 1e-3);
  EXPECT_NEAR(m.curve[0].controlled[1].damping_ratio, 0.030, 1e-3);
  // Every delay searched is on the curve.
  ASSERT_EQ(m.curve.size(), 61u);
  // Delay erodes the added damping monotonically, up to the margin and a little past it.
  for (size_t i = 1; i < m.curve.size() && i <= static_cast<size_t>(d) + 2; ++i) {
    EXPECT_LT(m.curve[i].controlled[1].damping_ratio, m.curve[i - 1].controlled[1].damping_ratio);
  }
  // Independent check: run the delayed loop. At the margin the energy decays; two periods past
  // it, it grows.
  double e0 = 0.0;
  const Eigen::Index steps = 40000;
  EXPECT_LT(EnergyAfter(p, r, 100.0, d, steps, &e0), e0) << "delay " << d;
  EXPECT_GT(EnergyAfter(p, r, 100.0, d + 2, steps, &e0), 10.0 * e0) << "delay " << d + 2;
  // The first unstable delay names the mode whose pole leaves the unit circle.
  const DelayPoint* first = m.first_unstable();
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(first->delay_steps, d + 1);
  EXPECT_GE(first->spectral_radius, 1.0);
  EXPECT_GE(first->worst.mode, 1);
  EXPECT_NEAR(first->worst.frequency_rad_s, r.basis.omega_rad_s(first->worst.mode - 1), 1e-12);
  EXPECT_GT(first->worst.share, 0.5);
}

TEST(SampledData, ZeroDelayApproachesTheContinuousLoop) {
  const DesignProblem p = scenario::ToDesignProblem(
      scenario::LoadScenario(std::string(DOFC_SOURCE_DIR) + "/deploy/scenarios/ex32.pbtxt"));
  const DesignResult r = RunDesign(p);
  for (double rate : {50.0, 500.0}) {
    const DelayMargin m = DelayMarginOf(p, r, rate, 0);
    ASSERT_EQ(m.curve.size(), 1u);
    for (size_t i = 0; i < 2; ++i) {
      const double tol = rate > 100 ? 2e-4 : 2e-3;
      EXPECT_NEAR(m.curve[0].controlled[i].damping_ratio, r.closed_loop.poles[i].damping_ratio,
                  tol)
          << rate << " Hz mode " << i + 1;
    }
  }
}

}  // namespace
}  // namespace dofc::design
