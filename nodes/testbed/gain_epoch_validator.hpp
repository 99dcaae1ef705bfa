#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <vector>

#include "dofc.h"
#include "transport/refusal_reason.hpp"
#include "transport/writer_pins.hpp"

namespace dofc::nodes {

/// A pair's check of the gain rows (dofc/gain) before it adopts an epoch. Every pair reads all
/// rows of an epoch (transient-local, keyed by station), so it can check the whole epoch, not
/// just its own row. A row is refused (the first rule broken is the reason) unless:
///  1. its three sequences have equal lengths, its stations are distinct and include the row's
///     own station, or are all empty (the station is not part of the epoch) (kBadLength);
///  2. every gain is finite (kNotFinite) and |gain| <= the bound: kMaxGain for the first epoch
///     adopted, afterwards kMaxGainGrowth times the largest |gain| of that first epoch, so an
///     epoch cannot scale the loop by orders of magnitude (kGainOutOfBound);
///  3. its epoch is above the one in force (kEpochNotNewer);
///  4. its activation step is in [0, k + kMaxActivationLeadSteps] of the pair's step k
///     (kActivationImplausible);
///  5. it comes from the pinned gain writer (the coordinator's; WriterPins; kSecondWriter);
///  6. it agrees with the epoch's other rows on the stations and the activation step
///     (kInconsistentEpoch).
/// When every row of an epoch is there (one per station of the epoch, plus this pair's own,
/// possibly empty, row), C1 and C2 are assembled from the rows and must be symmetric and
/// positive semidefinite (Theorem 2.1), with the tolerance kRelativeTolerance times the
/// matrix's largest |entry|: max |C - C^T| and -lambda_min((C + C^T)/2) at most that. An epoch
/// that fails is refused as a whole (kNotSymmetricPsd; its later rows too); the pair keeps the
/// epoch in force.
///
/// Not thread-safe. Offer never throws except std::bad_alloc.
class GainEpochValidator {
 public:
  static constexpr double kMaxGain = 1e12;       ///< [N s/m], [N/m]
  static constexpr double kMaxGainGrowth = 1e3;  ///< over the first epoch's largest |gain|
  static constexpr int64_t kMaxActivationLeadSteps = 1'000'000;
  static constexpr double kRelativeTolerance = 1e-9;

  /// A pair's own row of a checked epoch.
  struct Row {
    uint32_t epoch = 0;
    int64_t activation_step = 0;
    std::vector<uint32_t> stations;  ///< Empty: the pair is not part of the epoch.
    std::vector<double> rate, disp;  ///< Its row of C1 [N s/m] and C2 [N/m].
    /// The epoch's stations (also when this pair is not one of them), as far as known.
    std::vector<uint32_t> epoch_stations;
  };

  /// @param station this pair's station.
  GainEpochValidator(uint32_t station, std::function<bool(dds_instance_handle_t)> still_matched);

  /// Offers one received row from `writer`, the pair at step `k` (-1 before the loop) with
  /// epoch `in_force` (0: none). Returns kAccepted if it was stored (the epoch may still be
  /// incomplete) or the reason it, or the epoch it completed, was refused.
  transport::RefusalReason Offer(const dofc_wire_GainRow& row, dds_instance_handle_t writer,
                                 int64_t k, uint32_t in_force);

  /// The newest complete, checked epoch above `in_force` (the pair's own row of it), or none;
  /// forgets the epochs up to the one returned. The first one returned sets the gain bound.
  std::optional<Row> TakeReady(uint32_t in_force);

  /// Symmetric positive semidefinite within kRelativeTolerance of its largest |entry|.
  static bool SymmetricPsd(const Eigen::MatrixXd& c);

 private:
  struct Epoch {
    int64_t activation_step = 0;
    std::vector<uint32_t> stations;  // from the non-empty rows; empty until one arrived
    std::map<uint32_t, Row> rows;    // by station
    bool checked = false;            // complete and SPD
  };
  transport::RefusalReason CheckComplete(uint32_t epoch, Epoch& e);

  uint32_t station_;
  transport::WriterPins<int> pins_;
  std::map<uint32_t, Epoch> epochs_;
  std::set<uint32_t> refused_;
  double bound_ = kMaxGain;
  bool first_taken_ = false;
  uint32_t taken_ = 0;  // the newest epoch TakeReady returned
};

}  // namespace dofc::nodes
