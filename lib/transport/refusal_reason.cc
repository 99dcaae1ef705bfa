#include "transport/refusal_reason.hpp"

namespace dofc::transport {

const char* ReasonName(RefusalReason reason) noexcept {
  switch (reason) {
    case RefusalReason::kAccepted:
      return "accepted";
    case RefusalReason::kNotFinite:
      return "not_finite";
    case RefusalReason::kForceOutOfRange:
      return "force_out_of_range";
    case RefusalReason::kUnknownStation:
      return "unknown_station";
    case RefusalReason::kNotInEpoch:
      return "not_in_epoch";
    case RefusalReason::kStepOutOfWindow:
      return "step_out_of_window";
    case RefusalReason::kSecondWriter:
      return "second_writer";
    case RefusalReason::kWrongPartition:
      return "wrong_partition";
    case RefusalReason::kInvalidValue:
      return "invalid_value";
    case RefusalReason::kBadLength:
      return "bad_length";
    case RefusalReason::kGainOutOfBound:
      return "gain_out_of_bound";
    case RefusalReason::kEpochNotNewer:
      return "epoch_not_newer";
    case RefusalReason::kActivationImplausible:
      return "activation_implausible";
    case RefusalReason::kNotSymmetricPsd:
      return "not_symmetric_psd";
    case RefusalReason::kInconsistentEpoch:
      return "inconsistent_epoch";
    case RefusalReason::kUnknownWriter:
      return "unknown_writer";
    case RefusalReason::kNotOfThisRun:
      return "foreign_writer";
  }
  return "unknown_reason";
}

}  // namespace dofc::transport
