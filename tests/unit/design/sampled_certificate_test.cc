// The sampled-data condition of the certificate against independent time-domain simulations of
// the same loop (energy growth or decay), and its fixes checked by applying them.
#include "design/sampled_certificate.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <regex>

#include "model/chain.hpp"

namespace dofc::design {
namespace {

using ::testing::HasSubstr;

// The cantilever: 30 unit masses, springs of 100, 0.5 % modal damping, 3 pairs.
DesignProblem Cantilever(Criterion criterion) {
  DesignProblem p;
  p.structure = model::MakeChain({30, {1.0}, {100.0}, model::ChainSpec::Boundary::kFixedFree});
  p.structure.damping_model.kind = model::DampingModel::Kind::kModal;
  p.structure.damping_model.ratios = {0.005};
  p.place = 3;
  p.criterion = criterion;
  p.added_damping = {0.05, 0.04, 0.03};
  p.max_condition = 1e12;
  return p;
}

// Energy after `steps` of the loop simulated in the time domain, relative to the start.
double EnergyRatio(const DesignProblem& p, const DesignResult& r, const Gains& g, double rate,
                   Eigen::Index steps) {
  sim::DiscretePlant plant = SampledPlantOf(p, r, rate);
  const Eigen::VectorXd x0 =
      sim::InitialModalState(plant.continuous(), r.basis.omega_rad_s, {}, {}, true);
  plant.Reset(x0);
  const sim::LoopRun run = sim::SimulateSampledLoop(plant, g.rate, g.displacement, steps, 0);
  return sim::ModalEnergy(r.basis.omega_rad_s, run.states.col(steps)) /
         sim::ModalEnergy(r.basis.omega_rad_s, x0);
}

TEST(SampledCertificate, ThesisPlacementOnTheCantileverDoesNotFlyAt200Hz) {
  const DesignProblem p = Cantilever(Criterion::kThesis);
  const DesignResult r = RunDesign(p);
  ASSERT_TRUE(r.certificate.stable);  // Theorem 2.1 holds: the continuous loop is fine
  EXPECT_EQ(r.stations, (std::vector<int>{1, 2, 3}));
  const SampledCertificate c = CertifySampledLoop(p, r, {200.0, {}, 1e300});
  EXPECT_FALSE(c.stable);
  EXPECT_GT(c.spectral_radius, 1e3);
  // Independent: the time-domain loop blows up as fast as the spectral radius says.
  const double growth = EnergyRatio(p, r, r.gains, 200.0, 20);
  EXPECT_GT(growth, 1e10);
  EXPECT_NEAR(std::log(growth) / 20.0, 2.0 * std::log(c.spectral_radius),
              0.2 * 2.0 * std::log(c.spectral_radius));
  EXPECT_GT(c.worst.mode, 0);
  EXPECT_GT(c.worst.share, 0.0);
  ASSERT_FALSE(c.fixes.empty());
  EXPECT_THAT(c.fixes[0], HasSubstr("use --criterion conditioning"));
  const std::string text = SampledFailureText(c);
  EXPECT_THAT(text, HasSubstr("the sampled loop at 200 Hz is unstable"));
  EXPECT_THAT(text, HasSubstr(fmt::format("mode {} (", c.worst.mode)));
  EXPECT_THAT(text, HasSubstr("leaves the unit circle"));
}

TEST(SampledCertificate, ConditioningPlacementFliesAndDecays) {
  const DesignProblem p = Cantilever(Criterion::kConditioning);
  const DesignResult r = RunDesign(p);
  const SampledCertificate c = CertifySampledLoop(p, r, {200.0, {}, 1e300});
  EXPECT_TRUE(c.stable) << SampledFailureText(c);
  EXPECT_LT(c.spectral_radius, 1.0);
  EXPECT_TRUE(c.fixes.empty());
  EXPECT_LT(EnergyRatio(p, r, r.gains, 200.0, 4000), 1.0);
}

TEST(SampledCertificate, LowerTargetsFixIsStableWhenApplied) {
  // Stations given (no placement to change): the fix is a smaller gain; apply it and check.
  DesignProblem p = Cantilever(Criterion::kThesis);
  p.place = 0;
  p.stations = {1, 2, 3};
  const DesignResult r = RunDesign(p);
  const SampledCertificate c = CertifySampledLoop(p, r, {200.0, {}, 1e300});
  ASSERT_FALSE(c.stable);
  std::smatch m;
  std::string lower;
  for (const auto& f : c.fixes) {
    if (f.find("lower the targets") != std::string::npos) lower = f;
  }
  ASSERT_FALSE(lower.empty()) << fmt::format("{}", fmt::join(c.fixes, " | "));
  ASSERT_TRUE(std::regex_search(lower, m, std::regex("at most ([0-9.e+-]+) x"))) << lower;
  const double alpha = std::stod(m[1].str());
  Gains g = r.gains;
  g.rate *= alpha;
  g.displacement *= alpha;
  EXPECT_LT(EnergyRatio(p, r, g, 200.0, 4000), 1.0) << lower;
  // The stations were given: the placement fix says to move them.
  EXPECT_THAT(c.fixes[0], HasSubstr("move the pairs"));
}

TEST(SampledCertificate, DelaysEnterThroughTheSpec) {
  const DesignProblem p = Cantilever(Criterion::kConditioning);
  const DesignResult r = RunDesign(p);
  SampledLoopSpec spec{200.0, [](double rate) {
                         return Eigen::MatrixXi::Constant(3, 3, static_cast<int>(rate * 0.3));
                       },
                       10.0};
  const SampledCertificate c = CertifySampledLoop(p, r, spec, /*search_fixes=*/false);
  EXPECT_EQ(c.delay_steps, 60);
  EXPECT_EQ(c.dim, 60 + 3 * 60);  // a pure command delay: one line per pair
  // The age limit leaves every term out: the open loop, stable (modal damping).
  spec.max_data_age_s = 0.1;
  const SampledCertificate open = CertifySampledLoop(p, r, spec, false);
  EXPECT_TRUE(open.stable);
  EXPECT_EQ(open.dim, 60);
}

TEST(SampledCertificate, RefusesANonPositiveRate) {
  const DesignProblem p = Cantilever(Criterion::kConditioning);
  const DesignResult r = RunDesign(p);
  EXPECT_THROW(CertifySampledLoop(p, r, {0.0, {}, 1.0}), std::invalid_argument);
}

}  // namespace
}  // namespace dofc::design
