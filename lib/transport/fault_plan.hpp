#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "transport/topic_names.hpp"

namespace dofc::transport {

/// Topics the fault injector acts on: the control loop's cycle topics. Gain rows, status and
/// plant state are not injected (status liveliness is DDS's own; see README.md).
inline constexpr const char* kInjectableTopics[] = {kSensorTopic, kMeasurementTopic, kCommandTopic};

/// Extra delay added to a rule's fixed delay, drawn per sample.
struct JitterSpec {
  enum class Kind { kNone, kUniform, kNormal, kShiftedExponential, kPareto };
  Kind kind = Kind::kNone;  ///< Default: no jitter.
  /// Uniform: width [ms] (extra ~ U[0, scale]); normal: standard deviation [ms] (total delay
  /// clipped at 0); shifted exponential: mean [ms]; Pareto (Lomax): scale x_m [ms]. Default 0.
  double scale_ms = 0.0;
  double shape = 0.0;  ///< Pareto tail index alpha > 0. Default 0 (only read for kPareto).
};

/// Gilbert–Elliott two-state bursty loss, per sample. Loss is drawn in the current state, then
/// the state moves. With loss_good = 0 and loss_bad = 1 the mean burst is 1 / p_bad_to_good.
struct BurstLossSpec {
  bool enabled = false;        ///< Default: no bursty loss.
  double p_good_to_bad = 0.0;  ///< Per sample. Default 0.
  double p_bad_to_good = 0.0;  ///< Per sample. Default 0.
  double loss_good = 0.0;      ///< Loss probability in the good state. Default 0.
  double loss_bad = 1.0;       ///< Loss probability in the bad state. Default 1.
};

/// One fault rule on the links it selects (every selector empty: every link).
struct LinkRule {
  std::string from;   ///< Publishing node ("plant", "sa-3", ...); empty: any. Default empty.
  std::string to;     ///< Subscribing node; empty: any. Default empty.
  std::string topic;  ///< One of kInjectableTopics; empty: all. Default empty.
  double delay_ms = 0.0;  ///< Fixed delay [ms] >= 0. Default 0.
  JitterSpec jitter;
  double loss = 0.0;       ///< Bernoulli loss probability in [0, 1]. Default 0.
  BurstLossSpec burst;
  double duplicate = 0.0;  ///< Probability of a second delivery in [0, 1]. Default 0.
  /// Probability in [0, 1] that a sample is held one extra period, so that the next one
  /// overtakes it. Default 0.
  double reorder = 0.0;
  double start_s = 0.0;  ///< Active for run times [start_s, end_s). Default 0.
  double end_s = std::numeric_limits<double>::infinity();  ///< Default: to the end.
  std::string origin;    ///< Where it was written ("ex.pbtxt:12"), for messages. Default "".
};

/// The listed nodes are cut off from all the others for run times [start_s, end_s).
struct PartitionSpec {
  std::vector<std::string> nodes;
  double start_s = 0.0;
  double end_s = 0.0;
  std::string origin;
};

/// Everything a receiving node needs to inject faults the same way as every other node.
struct FaultPlan {
  enum class Clock { kLockstep, kRealtime };
  uint64_t seed = 0;  ///< Every random draw derives from it, per link. Default 0.
  std::vector<LinkRule> rules;
  std::vector<PartitionSpec> partitions;
  /// Lockstep: delays are whole periods of simulated time (a delay of d periods delivers the
  /// sample of step k at the receiver's step k + d). Realtime: wall-clock delays from arrival.
  Clock clock = Clock::kLockstep;
  double period_s = 0.01;  ///< Loop period [s] (> 0): converts steps to run time. Default 0.01.
  /// True when no rule and no partition can ever act: readers then pass samples straight on.
  bool empty() const { return rules.empty() && partitions.empty(); }
};

/// Node name checks: "plant", "coordinator", "recorder" or "sa-<positive integer>".
bool IsNodeName(const std::string& name);
/// The station of "sa-<station>", or 0 for other names.
uint32_t StationOfNode(const std::string& name);

/// Checks the numbers of every rule (ranges, windows, known topics, syntactically valid node
/// names) and that no two rules contradict each other (same selectors, overlapping windows,
/// both setting the delay or both setting a loss model), naming the rule's origin.
/// @throws std::invalid_argument "<origin>: network.rule: delay_ms = -1, expected >= 0".
void ValidateFaultPlan(const FaultPlan& plan);

/// JSON form (written by the launcher as faults.json, read by every node).
nlohmann::json FaultPlanToJson(const FaultPlan& plan);
/// @throws std::invalid_argument naming `origin` and the entry if a field is missing or wrong.
FaultPlan FaultPlanFromJson(const nlohmann::json& j, const std::string& origin);
/// Reads and validates a faults.json file. @throws std::invalid_argument naming the path.
FaultPlan LoadFaultPlan(const std::string& path);

}  // namespace dofc::transport
