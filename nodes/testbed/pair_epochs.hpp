#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "testbed/gain_epoch_validator.hpp"

namespace dofc::nodes {

/// One pair's gain epochs: the row in force and the next one, complete and checked
/// (GainEpochValidator::TakeReady), waiting for its activation step. A new epoch takes effect
/// at its activation step, for every pair alike; of two ready epochs the newer waits. Also
/// which refusals are worth saying: a refused epoch is reported once, not once per row. Plain
/// logic, no DDS; never throws except std::bad_alloc.
class PairEpochs {
 public:
  using Row = GainEpochValidator::Row;

  /// The row in force (epoch 0, no stations, before the first Activate).
  const Row& row() const { return row_; }
  bool has_next() const { return has_next_; }
  /// The epoch waiting for its activation step. Precondition: has_next().
  const Row& next() const { return next_; }

  /// A ready epoch: it becomes the next one if none waits or it is newer than the one that
  /// does. Returns whether it was taken.
  bool Offer(Row ready);
  /// Puts the next epoch in force (at the start, whatever its activation step).
  /// Precondition: has_next().
  void Activate();
  /// At the start of cycle `cycle` (a plant step): puts the next epoch in force if its
  /// activation step has come. Returns whether it did.
  bool ActivateAt(int64_t cycle);

  /// The epoch stations of the next epoch (MeasurementValidator::SetEpochStations); empty when
  /// none waits.
  std::vector<uint32_t> NextEpochStations() const;

  /// A row of `epoch` was refused: whether to say so, i.e. whether the refusal before it was
  /// of another epoch.
  bool FirstRefusalOf(uint32_t epoch);

 private:
  Row row_, next_;
  bool has_next_ = false;
  std::optional<uint32_t> last_refused_epoch_;  // none yet: the first refusal is always said
};

/// The stations of `needed` (a row's peers with a nonzero gain) that a pair listening to
/// `listen_to` (sorted; nullopt: every station) does not hear, in the order of `needed`. Their
/// terms can only be held or left out.
std::vector<uint32_t> UnheardStations(const std::vector<uint32_t>& needed,
                                      const std::optional<std::vector<int>>& listen_to);

}  // namespace dofc::nodes
