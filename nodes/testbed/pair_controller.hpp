#pragma once

#include <cstdint>
#include <vector>

#include "dofc.h"
#include "testbed/gain_epoch_validator.hpp"
#include "testbed/node_summaries.hpp"

namespace dofc::nodes {

/// A sensor/actuator pair's control step, without DDS: the gain row in force, the newest
/// delivered data per station, the cycle being answered, the DOFC command law
/// u_i = -(sum_j C1_ij y'_j + C2_ij y_j) with the data-age rule, and the counters the pair
/// reports. The pair node feeds it validated samples and writes what it returns.
///
/// A cycle is the plant step being answered. It begins (BeginCycle) when the pair's own sensor
/// sample of a newer step is delivered (realtime) or arrives (lockstep), the pair publishes its
/// measurement (Measurement), and ends with the command (Answer) once every peer of the row has
/// delivered that step, at the peer deadline, or when a newer cycle supersedes it.
/// Not thread-safe. Nothing allocates in the cycle once every station of the row was seen.
class PairController {
 public:
  using Row = GainEpochValidator::Row;

  /// @param station this pair's station; @param max_age_steps the data-age rule (terms from
  /// sensor samples older than this many steps are left out); @param lockstep the clock mode.
  PairController(uint32_t station, int max_age_steps, bool lockstep);

  /// The gain row in force from now on (an epoch switch; also the first row).
  void SetRow(Row row);
  const Row& row() const { return row_; }
  /// Whether this pair is part of the epoch in force (an empty row: it stays silent).
  bool active() const { return !row_.stations.empty(); }

  /// The pair's own sensor sample of plant step `step`, delivered; a newer one replaces it.
  void OwnSample(int64_t step, double rate, double displacement) noexcept;
  /// A peer's measurement (its own station's is ignored); a newer cycle of it replaces it.
  void PeerMeasurement(const dofc_wire_Measurement& m) noexcept;

  /// Whether `c` is newer than the cycle pending and the last one answered.
  bool IsNewCycle(int64_t c) const noexcept { return c > std::max(cycle_, last_cycle_); }
  /// Begins cycle `c` (precondition: IsNewCycle(c) and no cycle pending: Answer() it first).
  void BeginCycle(int64_t c) noexcept;
  /// The own measurement of the cycle just begun (sample_step -1 while no own sample was
  /// delivered yet). An inactive pair publishes nothing: then the cycle is closed here
  /// (counted as silent) and the caller must not write the returned sample.
  dofc_wire_Measurement Measurement() noexcept;
  /// The cycle being answered, or -1; the last one answered, or -1.
  int64_t cycle() const { return cycle_; }
  int64_t last_cycle() const { return last_cycle_; }
  bool pending() const { return cycle_ >= 0; }

  /// Every peer the row needs has delivered (realtime) or, lockstep, sent (`arrived(j)`: the
  /// newest step that arrived for station j, whatever the fault injector then did) the cycle.
  /// A peer whose rate and displacement gains in this row are both exactly zero (outside the
  /// communication graph) is not needed: its term is zero whatever it measured.
  template <class Arrived>
  bool PeersComplete(Arrived&& arrived) const {
    for (size_t t = 0; t < row_.stations.size(); ++t) {
      const uint32_t j = row_.stations[t];
      if (j == me_ || !Needed(t)) continue;
      if (lockstep_ ? arrived(j) < cycle_ : Of(j).cycle < cycle_) return false;
    }
    return true;
  }
  /// The peers this row needs (nonzero rate or displacement gain), in row order.
  std::vector<uint32_t> NeededPeers() const;

  /// Answers the pending cycle (precondition: pending()): the command with station, step,
  /// sample_step (the oldest sample used, -1 if none), epoch, terms_used and force; the caller
  /// stamps the times. Summed in station order, rate terms then displacement terms, as
  /// sim::DofcCommand does, so a lockstep run reproduces the offline loop bit for bit: the
  /// terms left out are those of zero gains, and adding +-0 to the running sum (which starts
  /// at +0) never changes it. terms_used counts the needed terms that entered u.
  dofc_wire_Command Answer() noexcept;

  int64_t commands() const { return commands_; }
  int64_t fresh_terms() const { return fresh_; }
  int64_t held_terms() const { return held_; }
  int64_t dropped_terms() const { return dropped_; }
  int64_t silent_cycles() const { return silent_; }
  const std::vector<int64_t>& age_histogram() const { return age_hist_; }
  /// The counters sa-<station>.json reports (at its top level): commands, silent_cycles,
  /// terms {fresh, held, left_out}, term_age_steps_histogram, max_age_steps, epoch.
  PairCountsSummary Counts() const;

 private:
  struct Latest {
    uint32_t station = 0;
    int64_t cycle = -1;      // the step the data was published in
    int64_t data_step = -1;  // the plant step of its sensor sample
    double rate = 0.0, disp = 0.0;
  };
  Latest& Slot(uint32_t station);
  // Whether the row's term t has a nonzero gain (the own term always counts).
  bool Needed(size_t t) const noexcept {
    return row_.stations[t] == me_ || row_.rate[t] != 0.0 || row_.disp[t] != 0.0;
  }
  const Latest& Of(uint32_t station) const noexcept;

  uint32_t me_;
  int max_age_steps_;
  bool lockstep_;
  Row row_;
  std::vector<Latest> latest_;  // small: one per station seen
  int64_t cycle_ = -1, last_cycle_ = -1;
  int64_t commands_ = 0, fresh_ = 0, held_ = 0, dropped_ = 0, silent_ = 0;
  std::vector<int64_t> age_hist_;
};

}  // namespace dofc::nodes
