#include "testbed/pair_controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <random>

#include "sim/discrete_plant.hpp"

namespace dofc::nodes {
namespace {

PairController::Row RowOf(uint32_t epoch, std::vector<uint32_t> stations, std::vector<double> rate,
                          std::vector<double> disp) {
  PairController::Row r;
  r.epoch = epoch;
  r.stations = std::move(stations);
  r.rate = std::move(rate);
  r.disp = std::move(disp);
  r.epoch_stations = r.stations;
  return r;
}

dofc_wire_Measurement Meas(uint32_t station, int64_t step, double rate, double disp,
                           int64_t sample_step = -2) {
  dofc_wire_Measurement m{};
  m.station = station;
  m.step = step;
  m.sample_step = sample_step == -2 ? step : sample_step;
  m.rate = rate;
  m.displacement = disp;
  return m;
}

TEST(PairController, CommandIsTheDofcLawBitForBitWithTheOfflineLoop) {
  // Three pairs; this is station 5's row of C1, C2 (random, seeded).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(-2.0, 2.0);
  Eigen::MatrixXd c1(3, 3), c2(3, 3);
  for (Eigen::Index i = 0; i < 9; ++i) {
    c1(i) = d(rng);
    c2(i) = d(rng);
  }
  const Eigen::VectorXd rate = Eigen::Vector3d(d(rng), d(rng), d(rng));
  const Eigen::VectorXd disp = Eigen::Vector3d(d(rng), d(rng), d(rng));
  Eigen::VectorXd u(3);
  sim::DofcCommand(c1, c2, rate, disp, u);

  const std::vector<uint32_t> stations{2, 5, 9};
  PairController p(5, 100, /*lockstep=*/false);
  p.SetRow(RowOf(1, stations, {c1(1, 0), c1(1, 1), c1(1, 2)}, {c2(1, 0), c2(1, 1), c2(1, 2)}));
  p.OwnSample(7, rate(1), disp(1));
  ASSERT_TRUE(p.IsNewCycle(7));
  p.BeginCycle(7);
  const dofc_wire_Measurement mine = p.Measurement();
  EXPECT_EQ(mine.station, 5u);
  EXPECT_EQ(mine.step, 7);
  EXPECT_EQ(mine.rate, rate(1));
  auto arrived = [](uint32_t) { return int64_t{-1}; };
  EXPECT_FALSE(p.PeersComplete(arrived));
  p.PeerMeasurement(Meas(2, 7, rate(0), disp(0)));
  EXPECT_FALSE(p.PeersComplete(arrived));
  p.PeerMeasurement(Meas(9, 7, rate(2), disp(2)));
  EXPECT_TRUE(p.PeersComplete(arrived));
  const dofc_wire_Command c = p.Answer();
  EXPECT_EQ(c.force, u(1));  // exactly: same order of the same operations
  EXPECT_EQ(c.terms_used, 3u);
  EXPECT_EQ(c.step, 7);
  EXPECT_EQ(c.sample_step, 7);
  EXPECT_EQ(c.epoch, 1u);
  EXPECT_FALSE(p.pending());
  EXPECT_EQ(p.last_cycle(), 7);
  EXPECT_EQ(p.fresh_terms(), 3);
}

TEST(PairController, HeldAndTooOldTermsAreCountedAndTheOldestSampleReported) {
  PairController p(2, /*max_age_steps=*/3, false);
  p.SetRow(RowOf(1, {2, 9, 11}, {1.0, 1.0, 1.0}, {0.0, 0.0, 0.0}));
  p.PeerMeasurement(Meas(9, 8, 10.0, 0.0));    // a step old: held
  p.PeerMeasurement(Meas(11, 5, 100.0, 0.0));  // 4 steps old: left out
  p.OwnSample(9, 1.0, 0.0);
  p.BeginCycle(9);
  p.Measurement();
  const dofc_wire_Command c = p.Answer();
  EXPECT_EQ(c.force, -11.0);
  EXPECT_EQ(c.terms_used, 2u);
  EXPECT_EQ(c.sample_step, 8);
  EXPECT_EQ(p.held_terms(), 1);
  EXPECT_EQ(p.dropped_terms(), 1);
  ASSERT_EQ(p.age_histogram().size(), 2u);
  EXPECT_EQ(p.age_histogram()[0], 1);
  EXPECT_EQ(p.age_histogram()[1], 1);
}

TEST(PairController, OlderDataNeverReplacesNewer) {
  PairController p(2, 100, false);
  p.SetRow(RowOf(1, {2, 9}, {0.0, 1.0}, {0.0, 0.0}));
  p.PeerMeasurement(Meas(9, 5, 50.0, 0.0));
  p.PeerMeasurement(Meas(9, 4, 40.0, 0.0));  // reordered by the network
  p.OwnSample(5, 0.0, 0.0);
  p.OwnSample(3, 99.0, 0.0);
  p.BeginCycle(5);
  EXPECT_EQ(p.Measurement().rate, 0.0);
  EXPECT_EQ(p.Answer().force, -50.0);
}

TEST(PairController, LockstepWaitsOnArrivalsAndSupersededCyclesAreNotNew) {
  PairController p(2, 100, /*lockstep=*/true);
  p.SetRow(RowOf(1, {2, 9}, {1.0, 1.0}, {0.0, 0.0}));
  p.OwnSample(0, 1.0, 0.0);
  p.BeginCycle(0);
  p.Measurement();
  int64_t arrived_9 = -1;
  auto arrived = [&](uint32_t j) { return j == 9 ? arrived_9 : int64_t{-1}; };
  EXPECT_FALSE(p.PeersComplete(arrived));
  arrived_9 = 0;  // sent, though the injector holds it
  EXPECT_TRUE(p.PeersComplete(arrived));
  p.Answer();
  EXPECT_FALSE(p.IsNewCycle(0));
  EXPECT_TRUE(p.IsNewCycle(1));
}

TEST(PairController, AnInactivePairClosesItsCycleSilently) {
  PairController p(4, 100, false);
  p.SetRow(RowOf(2, {}, {}, {}));
  EXPECT_FALSE(p.active());
  p.OwnSample(3, 1.0, 0.0);
  p.BeginCycle(3);
  p.Measurement();
  EXPECT_FALSE(p.pending());
  EXPECT_EQ(p.silent_cycles(), 1);
  EXPECT_EQ(p.commands(), 0);
  EXPECT_EQ(p.Counts().silent_cycles, 1);
}

TEST(PairController, DataOfAStationOutsideTheRowIsKeptForTheNextEpoch) {
  PairController p(2, 100, false);
  p.SetRow(RowOf(1, {2}, {1.0}, {0.0}));
  p.PeerMeasurement(Meas(9, 6, 3.0, 0.0));
  p.SetRow(RowOf(2, {2, 9}, {1.0, 1.0}, {0.0, 0.0}));
  p.OwnSample(6, 1.0, 0.0);
  p.BeginCycle(6);
  p.Measurement();
  EXPECT_EQ(p.Answer().force, -4.0);
}

// Outside the communication graph a row's gains are exactly zero: the pair neither waits for
// that peer nor counts its term, and the command still equals the offline law bit for bit.
TEST(PairController, ZeroGainPeersAreNotWaitedForAndTheLawIsUnchanged) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> d(-2.0, 2.0);
  Eigen::MatrixXd c1 = Eigen::MatrixXd::Zero(4, 4), c2 = Eigen::MatrixXd::Zero(4, 4);
  // A chain graph 0-1-2-3: station 5 (index 1) talks to 2 and 9 (indices 0 and 2) only.
  for (Eigen::Index i = 0; i < 4; ++i) {
    for (Eigen::Index j = std::max<Eigen::Index>(0, i - 1); j <= std::min<Eigen::Index>(3, i + 1);
         ++j) {
      c1(i, j) = d(rng);
      c2(i, j) = d(rng);
    }
  }
  const Eigen::Vector4d rate(d(rng), d(rng), d(rng), d(rng));
  const Eigen::Vector4d disp(d(rng), d(rng), d(rng), d(rng));
  Eigen::VectorXd u(4);
  sim::DofcCommand(c1, c2, rate, disp, u);

  PairController p(5, 100, /*lockstep=*/true);
  p.SetRow(RowOf(1, {2, 5, 9, 14}, {c1(1, 0), c1(1, 1), c1(1, 2), c1(1, 3)},
                 {c2(1, 0), c2(1, 1), c2(1, 2), c2(1, 3)}));
  EXPECT_EQ(p.NeededPeers(), (std::vector<uint32_t>{2, 9}));
  p.OwnSample(3, rate(1), disp(1));
  p.BeginCycle(3);
  p.Measurement();
  // Station 14 never sends anything: not needed.
  auto arrived = [](uint32_t j) { return j == 14 ? int64_t{-1} : int64_t{3}; };
  p.PeerMeasurement(Meas(2, 3, rate(0), disp(0)));
  p.PeerMeasurement(Meas(9, 3, rate(2), disp(2)));
  EXPECT_TRUE(p.PeersComplete(arrived));
  const dofc_wire_Command c = p.Answer();
  EXPECT_EQ(c.force, u(1));
  EXPECT_EQ(c.terms_used, 3u);
  EXPECT_EQ(p.fresh_terms(), 3);
  EXPECT_EQ(p.dropped_terms(), 0) << "the zero term is not a term left out";
}

}  // namespace
}  // namespace dofc::nodes
