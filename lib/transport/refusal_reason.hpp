#pragma once

#include <cstdint>

namespace dofc::transport {

/// Why a received sample was not used. Every validator (CommandValidator, MeasurementValidator,
/// SensorValidator, StatusValidator, the pairs' GainEpochValidator) returns one of these; the
/// names (ReasonName) are the keys of `refused` in the nodes' JSON and of report.json
/// `network.refused {topic: {reason: count}}`.
enum class RefusalReason : uint8_t {
  kAccepted = 0,           ///< Not refused.
  kNotFinite,              ///< A number is NaN or infinite.
  kForceOutOfRange,        ///< |force| above the plant's command limit [N].
  kUnknownStation,         ///< The station is none of the run's pairs.
  kNotInEpoch,             ///< The station is not part of the gain epoch in force (or pending).
  kStepOutOfWindow,        ///< step (or sample_step) outside the receiver's plausibility window.
  kSecondWriter,           ///< Another writer is pinned for this station / node name.
  kWrongPartition,         ///< Command writer's partition is not its station's (StationAuthority).
  kInvalidValue,           ///< Out of the type's domain (unknown NodeState, empty name, ...).
  kBadLength,              ///< GainRow sequences of different lengths, or not the epoch's stations.
  kGainOutOfBound,         ///< A gain entry above the documented bound.
  kEpochNotNewer,          ///< A gain epoch not above the one in force.
  kActivationImplausible,  ///< A gain epoch's activation step outside its window.
  kNotSymmetricPsd,        ///< The epoch's C1 or C2 is not symmetric positive semidefinite.
  kInconsistentEpoch,      ///< The rows of one epoch disagree (stations, activation step).
  /// The writer is not (yet) among the reader's matched publications, so its partition
  /// (StationAuthority) or run key (RunMembership) cannot be checked (a sample that overtook
  /// discovery); looked up again next time.
  kUnknownWriter,
  /// The writer does not carry the run's key in its USER_DATA (RunMembership): not one of this
  /// plain run's nodes (an intruder, a stale node of an earlier run, another testbed in the
  /// same partition).
  kNotOfThisRun,
};

/// Number of RefusalReason values (for tables indexed by reason).
inline constexpr int kRefusalReasonCount = static_cast<int>(RefusalReason::kNotOfThisRun) + 1;

/// The snake_case name of `reason` ("not_finite", "second_writer", ...). Never null.
const char* ReasonName(RefusalReason reason) noexcept;

}  // namespace dofc::transport
