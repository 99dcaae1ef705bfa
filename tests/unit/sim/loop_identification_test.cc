// The loop identification of the report step against the loop matrix of the true plant (which
// the identification never sees: it works from the recorded states and forces only).
#include "sim/loop_identification.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "model/chain.hpp"
#include "sim/delayed_loop.hpp"
#include "sim/discrete_plant.hpp"

namespace dofc::sim {
namespace {

using ::testing::HasSubstr;

struct Loop {
  model::Structure s;
  modal::ModalBasis basis;
  std::vector<int> stations{2, 5, 9};
  Eigen::MatrixXd c1, c2;
  Loop() {
    s = model::MakeChain({10, {1.0}, {10.0}, model::ChainSpec::Boundary::kFixedFixed});
    s.damping_model.kind = model::DampingModel::Kind::kModal;
    s.damping_model.ratios = {0.005};
    basis = modal::ComputeModes(s, 10);
    c1.resize(3, 3);
    c1 << 0.6, 0.2, 0.1, 0.2, 0.5, 0.15, 0.1, 0.15, 0.7;
    c2 = 0.3 * c1;
  }
  DiscretePlant Plant() const { return DiscretePlant(BuildPlant(s, basis, stations, {}), 0.01); }
  // Runs the delayed law for `steps` from a state in the first modes; the record.
  LoopRecord Run(const Eigen::MatrixXi& delays, Eigen::Index steps) const {
    DiscretePlant p = Plant();
    Eigen::VectorXd x0 = Eigen::VectorXd::Zero(p.state().size());
    x0(0) = 1.0;
    x0(1) = 0.3;
    x0(12) = 0.2;
    p.Reset(x0);
    DelayedDofcLaw law(c1, c2, delays, 1000);
    LoopRecord rec;
    rec.period_s = 0.01;
    rec.states.resize(p.state().size(), steps + 1);
    rec.forces.resize(3, steps);
    Eigen::VectorXd rate(3), disp(3), u(3);
    for (Eigen::Index k = 0; k < steps; ++k) {
      rec.states.col(k) = p.state();
      p.Outputs(rate, disp);
      law.Command(rate, disp, u);
      rec.forces.col(k) = u;
      p.Step(u);
    }
    rec.states.col(steps) = p.state();
    return rec;
  }
  LoopStructure Structure(const Eigen::MatrixXi& delays) const {
    const DiscretePlant p = Plant();
    return {p.continuous().c_rate, p.continuous().c_disp, delays, 1000, {}};
  }
};

// Largest distance from each true pole to the nearest identified one, relative to |s|, over
// the poles with |z| > 1e-3 at T = 0.01 s (near z = 0 the delay line's eigenvalues form a
// defective cluster that no finite-precision method places: they decay within a few steps).
double WorstPoleError(const std::vector<Pole>& truth, const std::vector<Pole>& got) {
  double worst = 0.0;
  int compared = 0;
  for (const auto& t : truth) {
    if (std::exp(t.s.real() * 0.01) <= 1e-3) continue;
    worst = std::max(worst, std::abs(NearestPole(got, t).s - t.s) / std::abs(t.s));
    ++compared;
  }
  EXPECT_GE(compared, 10);  // every structural mode at least
  return worst;
}

TEST(IdentifyLoop, UndelayedLoopGivesTheTruePoles) {
  // u_k depends on x_k: A and B are not separately identifiable, A + B G C is, and is enough.
  Loop l;
  const Eigen::MatrixXi d = Eigen::MatrixXi::Zero(3, 3);
  const LoopIdentification id = IdentifyLoop(l.Run(d, 3000), l.Structure(d));
  ASSERT_TRUE(id.ok) << id.note;
  const auto truth =
      DiscreteToContinuousPoles(DelayedLoopMatrix(l.Plant(), l.c1, l.c2, d, 1000), 0.01);
  EXPECT_LT(WorstPoleError(truth, id.poles), 1e-6);
  EXPECT_LT((id.c1 - l.c1).norm(), 1e-8 * l.c1.norm());
  EXPECT_LT((id.c2 - l.c2).norm(), 1e-8 * l.c2.norm());
  EXPECT_LT(id.law_residual, 1e-10);
  EXPECT_EQ(id.states, 20);
}

TEST(IdentifyLoop, PerTermDelaysGiveTheTruePolesAtThePredictionsOrder) {
  Loop l;
  Eigen::MatrixXi d(3, 3);
  d << 1, 3, 3, 3, 1, 3, 3, 3, 1;
  const LoopIdentification id = IdentifyLoop(l.Run(d, 3000), l.Structure(d));
  ASSERT_TRUE(id.ok) << id.note;
  const Eigen::MatrixXd f = DelayedLoopMatrix(l.Plant(), l.c1, l.c2, d, 1000);
  EXPECT_EQ(id.states, f.rows());  // 20 + 2 * 3 * 2 + 3: no (delay x state) blow-up
  EXPECT_EQ(f.rows(), 35);
  EXPECT_LT(WorstPoleError(DiscreteToContinuousPoles(f, 0.01), id.poles), 1e-6);
  EXPECT_LT((id.c1 - l.c1).norm(), 1e-8 * l.c1.norm());
}

TEST(IdentifyLoop, SeedsAreFollowedByNewtonOnThePlantOrderMatrix) {
  Loop l;
  Eigen::MatrixXi d(3, 3);
  d << 1, 3, 3, 3, 1, 3, 3, 3, 1;
  const Eigen::MatrixXd f = DelayedLoopMatrix(l.Plant(), l.c1, l.c2, d, 1000);
  const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(f, false).eigenvalues();
  // Seeds: the true structural eigenvalues, each moved by 1e-4 (as the prediction is near the
  // measurement; the delay line packs roots closely, so a far seed may reach a neighbour).
  LoopStructure st = l.Structure(d);
  std::vector<std::complex<double>> truth;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (z(i).imag() > 0.0 && std::abs(z(i)) > 0.5) truth.push_back(z(i));
  }
  ASSERT_GE(truth.size(), 10u);
  for (const auto& t : truth) st.seeds.push_back(t * (1.0 + 1e-4));
  const LoopIdentification id = IdentifyLoop(l.Run(d, 3000), st);
  ASSERT_TRUE(id.ok) << id.note;
  ASSERT_EQ(id.followed.size(), truth.size());
  EXPECT_TRUE(id.poles.empty());  // no eigendecomposition was needed
  for (size_t i = 0; i < truth.size(); ++i) {
    ASSERT_TRUE(id.followed[i].has_value()) << i;
    const std::complex<double> s = std::log(truth[i]) / 0.01;
    EXPECT_LT(std::abs(id.followed[i]->s - s) / std::abs(s), 1e-9) << i;
  }
  // The true plant's roots are the loop matrix's eigenvalues.
  const DiscretePlant p = l.Plant();
  for (const auto& t : truth) {
    const auto r = RefineLoopPole(p.ad(), p.bd(), p.continuous().c_rate, p.continuous().c_disp,
                                  l.c1, l.c2, d, 1000, t * (1.0 + 1e-4));
    ASSERT_TRUE(r.has_value());
    EXPECT_LT(std::abs(*r - t), 1e-12);
  }
}

TEST(IdentifyLoop, ZeroTrajectoryIsNotMeasured) {
  Loop l;
  const Eigen::MatrixXi d = Eigen::MatrixXi::Zero(3, 3);
  LoopRecord rec{Eigen::MatrixXd::Zero(20, 101), Eigen::MatrixXd::Zero(3, 100), 0.01};
  const LoopIdentification id = IdentifyLoop(rec, l.Structure(d));
  EXPECT_FALSE(id.ok);
  EXPECT_THAT(id.note, HasSubstr("identically zero"));
}

TEST(IdentifyLoop, TooFewStepsAndNoForceAreSaid) {
  Loop l;
  const Eigen::MatrixXi d = Eigen::MatrixXi::Zero(3, 3);
  const LoopIdentification shortrun = IdentifyLoop(l.Run(d, 40), l.Structure(d));
  EXPECT_FALSE(shortrun.ok);
  EXPECT_THAT(shortrun.note, HasSubstr("too few steps"));
  LoopRecord free = l.Run(d, 500);
  free.forces.setZero();
  const LoopIdentification none = IdentifyLoop(free, l.Structure(d));
  EXPECT_FALSE(none.ok);
  EXPECT_THAT(none.note, HasSubstr("no force"));
}

TEST(IdentifyLoop, NonFiniteRecordIsRefused) {
  Loop l;
  const Eigen::MatrixXi d = Eigen::MatrixXi::Zero(3, 3);
  LoopRecord rec = l.Run(d, 500);
  rec.states(3, 200) = std::numeric_limits<double>::quiet_NaN();
  const LoopIdentification id = IdentifyLoop(rec, l.Structure(d));
  EXPECT_FALSE(id.ok);
  EXPECT_THAT(id.note, HasSubstr("not finite"));
}

}  // namespace
}  // namespace dofc::sim
