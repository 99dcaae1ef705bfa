// A pair's gain epochs (the row in force, the next one waiting for its activation step, which
// refusals to report) and the stations a row needs that the pair does not hear; no DDS.
#include "testbed/pair_epochs.hpp"

#include <gtest/gtest.h>

namespace dofc::nodes {
namespace {

using Row = PairEpochs::Row;

Row Epoch(uint32_t epoch, int64_t activation_step, std::vector<uint32_t> stations = {2, 9}) {
  Row r;
  r.epoch = epoch;
  r.activation_step = activation_step;
  r.stations = stations;
  r.rate.assign(stations.size(), 0.1);
  r.disp.assign(stations.size(), 0.2);
  r.epoch_stations = stations;
  return r;
}

TEST(PairEpochs, TheFirstEpochIsPutInForceAtTheStartWhateverItsActivationStep) {
  PairEpochs e;
  EXPECT_EQ(e.row().epoch, 0u);
  EXPECT_TRUE(e.row().stations.empty());
  EXPECT_FALSE(e.has_next());
  EXPECT_TRUE(e.NextEpochStations().empty());
  EXPECT_TRUE(e.Offer(Epoch(1, 500)));
  EXPECT_TRUE(e.has_next());
  EXPECT_EQ(e.NextEpochStations(), (std::vector<uint32_t>{2, 9}));
  e.Activate();
  EXPECT_FALSE(e.has_next());
  EXPECT_EQ(e.row().epoch, 1u);
  EXPECT_EQ(e.row().stations, (std::vector<uint32_t>{2, 9}));
  EXPECT_TRUE(e.NextEpochStations().empty());
}

TEST(PairEpochs, ANextEpochTakesEffectAtItsActivationStepAndOnlyANewerOneReplacesIt) {
  PairEpochs e;
  e.Offer(Epoch(1, 0));
  e.Activate();
  EXPECT_FALSE(e.ActivateAt(10));  // nothing waits
  EXPECT_TRUE(e.Offer(Epoch(3, 100, {9})));
  EXPECT_FALSE(e.Offer(Epoch(2, 50)));  // older than the one waiting
  EXPECT_FALSE(e.Offer(Epoch(3, 60)));  // the same epoch again
  EXPECT_EQ(e.next().activation_step, 100);
  EXPECT_EQ(e.NextEpochStations(), (std::vector<uint32_t>{9}));
  EXPECT_FALSE(e.ActivateAt(99));
  EXPECT_EQ(e.row().epoch, 1u);
  EXPECT_TRUE(e.ActivateAt(100));
  EXPECT_EQ(e.row().epoch, 3u);
  EXPECT_FALSE(e.has_next());
  // A later one waiting, overtaken by a newer one before its step came.
  EXPECT_TRUE(e.Offer(Epoch(4, 300)));
  EXPECT_TRUE(e.Offer(Epoch(5, 200, {})));  // this pair is not part of epoch 5
  EXPECT_TRUE(e.ActivateAt(250));
  EXPECT_EQ(e.row().epoch, 5u);
  EXPECT_TRUE(e.row().stations.empty());
}

TEST(PairEpochs, ARefusedEpochIsReportedOncePerRunOfItsRows) {
  PairEpochs e;
  EXPECT_TRUE(e.FirstRefusalOf(4));
  EXPECT_FALSE(e.FirstRefusalOf(4));  // its other rows
  EXPECT_TRUE(e.FirstRefusalOf(5));
  EXPECT_TRUE(e.FirstRefusalOf(4));  // again after another epoch's refusal
  // Epoch 0 too: the first refusal of a run is said whatever its epoch.
  PairEpochs fresh;
  EXPECT_TRUE(fresh.FirstRefusalOf(0));
  EXPECT_FALSE(fresh.FirstRefusalOf(0));
}

TEST(UnheardStations, ThoseARowNeedsOutsideTheListenedStations) {
  const std::vector<uint32_t> needed{9, 3, 5};
  EXPECT_TRUE(UnheardStations(needed, std::nullopt).empty());      // listens to every station
  EXPECT_EQ(UnheardStations(needed, std::vector<int>{}), needed);  // decentralised
  EXPECT_EQ(UnheardStations(needed, std::vector<int>{3, 4}), (std::vector<uint32_t>{9, 5}));
  EXPECT_TRUE(UnheardStations(needed, std::vector<int>{3, 5, 9}).empty());
  EXPECT_TRUE(UnheardStations({}, std::vector<int>{1}).empty());
}

}  // namespace
}  // namespace dofc::nodes
