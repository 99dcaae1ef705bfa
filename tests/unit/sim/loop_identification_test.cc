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

// The delayed DOFC law closed on `p` (from its current state) for `steps` at T = 0.01 s.
LoopRecord Record(DiscretePlant& p, const Eigen::MatrixXd& c1, const Eigen::MatrixXd& c2,
                  const Eigen::MatrixXi& delays, Eigen::Index steps) {
  const Eigen::Index n = c1.rows();
  DelayedDofcLaw law(c1, c2, delays, 1000);
  LoopRecord rec{Eigen::MatrixXd(p.state().size(), steps + 1), Eigen::MatrixXd(n, steps), 0.01};
  Eigen::VectorXd rate(n), disp(n), u(n);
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
    return Record(p, c1, c2, delays, steps);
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

// Why the report step checks the identified poles on parts of the record: 32 pairs on a
// 64-mode chain, a free decay from the thesis' step, exact data. The identified plant and law
// fit to rounding, yet poles come out wrong (the identified loop has 128 + 0 states, and the
// record does not pin every direction); the poles on which the whole record and its first and
// last 60 % agree are the true ones, and each mode's own one-step fit is close to the truth.
TEST(IdentifyLoop, ManyPairsFitToRoundingButOnlyPolesThePartsAgreeOnAreTrue) {
  const int dof = 64, n = 32;
  model::Structure s =
      model::MakeChain({dof, {1.0}, {10.0}, model::ChainSpec::Boundary::kFixedFixed});
  s.damping_model.kind = model::DampingModel::Kind::kModal;
  s.damping_model.ratios = {0.005};
  const modal::ModalBasis basis = modal::ComputeModes(s, dof);
  std::vector<int> stations;
  for (int i = 0; i < n; ++i) stations.push_back(2 * i + 2);
  std::srand(7);
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(n, n);
  const Eigen::MatrixXd c1 = 0.02 * a * a.transpose() / n + 0.05 * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd c2 = Eigen::MatrixXd::Zero(n, n);
  const Eigen::MatrixXi d = Eigen::MatrixXi::Zero(n, n);
  DiscretePlant p(BuildPlant(s, basis, stations, {}), 0.01);
  const Eigen::Index dim = p.state().size(), steps = 2000;
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(dim);
  const Eigen::VectorXd& w = basis.omega_rad_s;
  for (int i = 0; i < dof; ++i) x0(i) = w(0) * w(0) / (w(i) * w(i));
  p.Reset(x0);
  const LoopRecord rec = Record(p, c1, c2, d, steps);
  // The true poles, one per mode (ascending frequency = mode order here), as seeds.
  const Eigen::VectorXcd z =
      Eigen::EigenSolver<Eigen::MatrixXd>(DelayedLoopMatrix(p, c1, c2, d, 1000), false)
          .eigenvalues();
  std::vector<std::complex<double>> truth;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (z(i).imag() > 0.0) truth.push_back(z(i));
  }
  std::sort(truth.begin(), truth.end(), [](auto x, auto y) { return std::arg(x) < std::arg(y); });
  ASSERT_EQ(truth.size(), static_cast<size_t>(dof));
  LoopStructure st{p.continuous().c_rate, p.continuous().c_disp, d, 1000, {}};
  for (const auto& t : truth) st.seeds.push_back(t * (1.0 + 1e-4));
  auto zeta = [](std::complex<double> zz) {
    const std::complex<double> sc = std::log(zz) / 0.01;
    return -sc.real() / std::abs(sc);
  };
  const LoopIdentification whole = IdentifyLoop(rec, st);
  ASSERT_TRUE(whole.ok) << whole.note;
  EXPECT_LT(whole.plant_residual, 1e-9);
  EXPECT_LT(whole.law_residual, 1e-9);
  std::vector<LoopIdentification> parts;
  const Eigen::Index len = steps * 6 / 10;
  for (const Eigen::Index k0 : {Eigen::Index{0}, steps - len}) {
    parts.push_back(IdentifyLoop(
        {rec.states.middleCols(k0, len + 1), rec.forces.middleCols(k0, len), 0.01}, st));
    ASSERT_TRUE(parts.back().ok) << parts.back().note;
  }
  int wrong = 0, agreed = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    const double t = zeta(truth[i]);
    ASSERT_TRUE(whole.followed[i].has_value()) << i;
    const double got = whole.followed[i]->damping_ratio;
    if (std::abs(got - t) > 0.2 * t) ++wrong;
    bool agree = true;
    for (const auto& part : parts) {
      agree = agree && part.followed[i] &&
              std::abs(part.followed[i]->damping_ratio - got) <= 0.02 * std::abs(got) + 1e-4;
    }
    if (agree) {
      ++agreed;
      EXPECT_NEAR(got, t, 0.05 * t) << "mode " << i + 1 << ": the parts agree on a wrong pole";
    }
    // The mode's own fit.
    const ModalFit own = FitModePole(rec.states, static_cast<Eigen::Index>(i), w(i), 0.01);
    ASSERT_TRUE(own.ok) << own.note;
    if (i < 32) {
      EXPECT_NEAR(own.pole.damping_ratio, t, 0.25 * t) << "mode " << i + 1;
    }
  }
  EXPECT_GE(wrong, 5);  // the reason for the check; fewer would mean the identification improved
  EXPECT_GE(agreed, 1);
}

// A single damped oscillator sampled exactly: the fit is the continuous pole to rounding, and
// bad records say why.
TEST(FitModePole, ExactDampedOscillatorAndRecordsThatCannotTell) {
  const double w = 2.0, z = 0.03, t = 0.01, wd = w * std::sqrt(1 - z * z);
  Eigen::MatrixXd states(2, 800);
  for (Eigen::Index k = 0; k < states.cols(); ++k) {
    const double tk = static_cast<double>(k) * t, e = std::exp(-z * w * tk);
    states(0, k) = e * std::cos(wd * tk);
    states(1, k) = e * (-z * w * std::cos(wd * tk) - wd * std::sin(wd * tk));
  }
  const ModalFit fit = FitModePole(states, 0, w, t);
  ASSERT_TRUE(fit.ok) << fit.note;
  EXPECT_NEAR(fit.pole.damping_ratio, z, 1e-10);
  EXPECT_NEAR(fit.pole.frequency_rad_s, w, 1e-9);
  EXPECT_LT(fit.residual, 1e-12);
  EXPECT_EQ(fit.samples, 799);
  const ModalFit few = FitModePole(states.leftCols(6), 0, w, t);
  EXPECT_FALSE(few.ok);
  EXPECT_THAT(few.note, HasSubstr("5 samples of mode 1 above 1e-9 of its peak; 8 needed"));
  Eigen::MatrixXd creep(2, 100);  // overdamped: no oscillatory pole
  for (Eigen::Index k = 0; k < creep.cols(); ++k) {
    creep(0, k) =
        std::exp(-0.5 * static_cast<double>(k) * t) + std::exp(-3.0 * static_cast<double>(k) * t);
    creep(1, k) = -0.5 * std::exp(-0.5 * static_cast<double>(k) * t) -
                  3.0 * std::exp(-3.0 * static_cast<double>(k) * t);
  }
  const ModalFit real = FitModePole(creep, 0, w, t);
  EXPECT_FALSE(real.ok);
  EXPECT_THAT(real.note, HasSubstr("no oscillatory pole"));
}

}  // namespace
}  // namespace dofc::sim
