#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

/// @file
/// What the testbed's processes hand to the launcher (and to `dofc report`) when they stop:
/// plant.json, sa-<station>.json and coordinator.json, as typed structs. Each node fills its
/// struct and dumps it; the readers read the file once (Read*Summary) and use the fields.
///
/// The JSON layout is a contract (users and tests read the files): every struct serialises to
/// exactly the keys the nodes have always written. Members that are free-form sub-documents
/// produced by other libraries (fault injection counters, refusals, the security census,
/// latency summaries) stay nlohmann::json and are passed through unchanged.
///
/// from_json is validation at the edge: a file written by another process is untrusted, so a
/// missing key or a value of the wrong type throws SummaryKeyError naming the key, and
/// Read*Summary turns it into a SummaryError naming the file too.

namespace dofc::nodes {

/// A node's summary file that is not what its writer writes (unreadable, not JSON, a key
/// missing or of the wrong type); what() names the file, the key and what was expected, and
/// points at the writing node's log.
class SummaryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A key of a summary missing or of the wrong type (from_json): what() is "key `K`: PROBLEM",
/// e.g. "key `interlock.step`: got string, expected integer or null".
class SummaryKeyError : public SummaryError {
 public:
  /// @param key the path of the key in the document ("steps", "interlock.step",
  ///     "epochs[2].first_step"); empty for the document itself.
  /// @param problem what is wrong, e.g. "missing, expected boolean".
  SummaryKeyError(std::string key, std::string problem);
  const std::string& key() const { return key_; }
  const std::string& problem() const { return problem_; }
  /// The same problem one level down: `outer` is the key (or "[i]") that holds this one.
  SummaryKeyError Within(const std::string& outer) const;

 private:
  std::string key_;
  std::string problem_;
};

// ---------------------------------------------------------------------------------------------
// plant.json

/// plant.json `trajectory`: what the plant streamed to trajectory.csv (TrajectoryStream).
struct TrajectoryFileSummary {
  std::string path = "trajectory.csv";  ///< Relative to the run directory.
  std::string status = "ok";            ///< "ok", "capped", "disk_full" or "error".
  int64_t rows = 0;                     ///< Whole rows known to be in the file.
  uint64_t bytes = 0;                   ///< Bytes known to be in the file.
  int64_t last_step = -1;               ///< Step of the last row accepted; -1: none.
  std::optional<uint64_t> max_bytes;    ///< Size cap [bytes]; nullopt (null): no cap.
  int64_t stalls = 0;                   ///< Times the loop waited for the disk.
  std::optional<std::string> error;     ///< What went wrong; nullopt (null) when ok.
  bool operator==(const TrajectoryFileSummary&) const = default;
};

/// plant.json `epochs[i]`: when the commands of a gain epoch first acted at the plant.
struct CommandEpochSummary {
  uint32_t epoch = 0;                     ///< The coordinator's gain epoch.
  int64_t first_step = 0;                 ///< First step any pair's command of it acted.
  std::optional<int64_t> all_pairs_step;  ///< First step all pairs' did; nullopt (null): never.
  bool operator==(const CommandEpochSummary&) const = default;
};

/// plant.json `events[i]`: a station's actuator watchdog zeroing it, or its commands resuming.
struct CommandEventSummary {
  int64_t step = 0;   ///< The plant step.
  int station = 0;    ///< 1-based station.
  std::string event;  ///< "watchdog_zero" or "command_resumed".
  bool operator==(const CommandEventSummary&) const = default;
};

/// What the plant's CommandCollector counted; written at plant.json's top level (flattened),
/// not under a key of its own.
struct CommandCountsSummary {
  /// {p50, p99, p999, max, mean [µs], samples} of every timed command (sensor sample published
  /// -> command taken): runtime::LatencyHistogram::SummaryUs, passed through as it is.
  nlohmann::json latency_us;
  nlohmann::json late_latency_us;       ///< The same for the commands after their deadline.
  nlohmann::json latency_histogram_us;  ///< LatencyHistogram::BinsUs (report.html's plot).
  int64_t late = 0;                     ///< (step, station) whose command missed the deadline.
  int64_t missing = 0;                  ///< (step, station) with zero force for lack of a command.
  int64_t held = 0;              ///< (step, station) with an older command applied (realtime).
  int64_t stale = 0;             ///< Commands that arrived after their step.
  int64_t too_old = 0;           ///< Commands refused by the data-age rule.
  int64_t untimed_commands = 0;  ///< Commands without a usable timestamp.
  std::vector<int64_t> command_age_steps_histogram;  ///< [age in steps] -> commands applied.
  std::vector<CommandEpochSummary> epochs;           ///< Per gain epoch, in epoch order.
  std::vector<CommandEventSummary> events;           ///< Watchdog events, in step order.
  bool operator==(const CommandCountsSummary&) const = default;
};

/// plant.json `interlock`: the plant's safety check and whether (and why) it tripped.
struct InterlockSummary {
  bool tripped = false;
  std::string kind = "none";          ///< sim::TripKindName ("none" when not tripped).
  std::optional<std::string> reason;  ///< One line; nullopt (null) when not tripped.
  std::optional<int64_t> step;        ///< Step of the trip; nullopt (null) when not tripped.
  std::optional<int> pair;            ///< 1-based station at fault, if one pair was.
  double initial_energy = 0.0;        ///< E(0) [J, thesis eq. 2.66].
  double max_energy_ratio = 0.0;      ///< Trip when E > max_energy_ratio × E(0) [1].
  std::optional<double> max_force;    ///< Force limit [N]; nullopt (null): none.
  std::string action;                 ///< What the plant does on a trip (prose).
  bool operator==(const InterlockSummary&) const = default;
};

/// plant.json `validation.command_step_window`: steps accepted around the plant's own.
struct StepWindowSummary {
  int64_t behind = 0;  ///< Steps behind the plant's step accepted [steps].
  int64_t ahead = 0;   ///< Steps ahead accepted [steps].
  bool operator==(const StepWindowSummary&) const = default;
};

/// plant.json `validation`: the command validator's limits.
struct CommandValidationSummary {
  double max_force_n = 0.0;  ///< Commands above this force are refused [N].
  StepWindowSummary command_step_window;
  bool operator==(const CommandValidationSummary&) const = default;
};

/// plant.json `schedule` (realtime; null in lockstep): how the plant kept its step schedule
/// (StepSchedule). Every late step stays counted, whatever the policy.
struct ScheduleSummary {
  std::string policy;          ///< "catch-up" or "re-anchor" (StepSchedule::Policy).
  int64_t overruns = 0;        ///< Steps begun a whole period after their due time.
  int64_t after_deadline = 0;  ///< Steps begun after their command deadline (overruns too).
  int64_t slips = 0;           ///< Re-anchorings of the schedule (re-anchor only).
  double slipped_ms = 0.0;     ///< Wall time they skipped: simulated time trails it by this [ms].
  double max_behind_ms = 0.0;  ///< The latest a step began after its due time [ms].
  bool operator==(const ScheduleSummary&) const = default;
};

/// plant.json: what the plant node wrote when its loop ended.
struct PlantSummary {
  std::string mode;          ///< "lockstep" or "realtime".
  double rate_hz = 0.0;      ///< Loop rate [Hz].
  uint64_t steps = 0;        ///< Steps run [periods of 1/rate_hz].
  bool interrupted = false;  ///< Stopped before its last step without an interlock trip.
  /// Why the plant stopped the run early on its own ("disk full", "trajectory write failed");
  /// nullopt (null) otherwise.
  std::optional<std::string> stop_reason;
  TrajectoryFileSummary trajectory;  ///< `trajectory`.
  CommandCountsSummary commands;     ///< The collector's counters (top-level keys).
  uint64_t write_failures = 0;       ///< DDS writes that failed (state, sensor, status).
  InterlockSummary interlock;        ///< `interlock`.
  int64_t saturated = 0;             ///< Actuator forces clipped, summed over steps and pairs.
  int64_t overruns = 0;              ///< Steps a whole period behind the wall clock (realtime).
  std::optional<ScheduleSummary> schedule;  ///< Realtime: the schedule's counters; else null.
  int64_t unconverged_steps = 0;     ///< Steps whose implicit integrator did not converge.
  std::string integrator;            ///< The plant integrator's name.
  int plant_threads = 1;             ///< Threads of its passes (run.plant_threads).
  /// With plant_threads > 1: the share of the passes' rows its helper threads did [0, 1];
  /// nullopt (null) with one thread or when no pass ran (the exact plant, a short chain).
  std::optional<double> helper_share;
  std::string reaction;              ///< How the loop wakes on commands ("listener", "waitset").
  std::optional<int> realtime_priority;  ///< SCHED_FIFO priority in use; nullopt (null): none.
  double watchdog_s = 0.0;               ///< Actuator watchdog [s].
  int max_age_steps = 0;                 ///< Data-age rule: oldest command used [steps].
  /// The fault injector's counters (transport::FaultInjector::CountersJson); null: none.
  nlohmann::json injection;
  uint64_t dds_sample_lost = 0;  ///< Cyclone's sample-lost count of the command reader.
  /// The command authority's report (transport::CommandAuthority::Report), as it is.
  nlohmann::json command_authority;
  nlohmann::json refused;               ///< transport::RefusalLog::Json: {topic: {reason: count}}.
  nlohmann::json refused_writers;       ///< transport::RefusalLog::WritersJson, per writer.
  CommandValidationSummary validation;  ///< `validation`.
  bool secure = false;                  ///< DDS Security on for the plant's participant.
  /// The participant census (transport::ParticipantCensus::Report) with `enabled`, as it is.
  nlohmann::json security;
  uint64_t dds_sample_rejected = 0;  ///< Cyclone's sample-rejected count of the command reader.
  bool operator==(const PlantSummary&) const = default;
};

// ---------------------------------------------------------------------------------------------
// sa-<station>.json

/// sa-<station>.json `terms`: the gain terms that entered the pair's commands.
struct PairTermsSummary {
  int64_t fresh = 0;     ///< Terms computed from data of the current step.
  int64_t held = 0;      ///< Terms from older data (within the data-age rule).
  int64_t left_out = 0;  ///< Needed terms without data young enough: left out of u.
  bool operator==(const PairTermsSummary&) const = default;
};

/// What a PairController counted; written at sa-<station>.json's top level (flattened).
struct PairCountsSummary {
  int64_t commands = 0;       ///< Commands published.
  int64_t silent_cycles = 0;  ///< Cycles without a command (not in the epoch in force).
  PairTermsSummary terms;     ///< `terms`.
  std::vector<int64_t> term_age_steps_histogram;  ///< [age in steps] -> terms used.
  int max_age_steps = 0;                          ///< Data-age rule: oldest data used [steps].
  uint32_t epoch = 0;                             ///< The gain epoch in force at the end.
  bool operator==(const PairCountsSummary&) const = default;
};

/// sa-<station>.json: what a sensor/actuator pair node wrote when it stopped.
struct PairSummary {
  std::string name;             ///< The node's name, "sa-<station>".
  PairCountsSummary counts;     ///< The controller's counters (top-level keys).
  uint64_t write_failures = 0;  ///< DDS writes that failed (command, measurement, status).
  /// The peers whose measurements this pair takes (1-based stations); nullopt: all (written
  /// as the string "all").
  std::optional<std::vector<int>> listens_to;
  uint32_t peer_writers_matched = 0;  ///< Measurement writers matched when the loop started.
  uint64_t measurement_samples = 0;   ///< Measurement samples taken from DDS.
  uint64_t rows_needing_unheard_stations = 0;  ///< Gain rows needing a station not listened to.
  uint64_t dds_sample_lost = 0;    ///< Cyclone's sample-lost count of the measurement reader.
  nlohmann::json refused;          ///< transport::RefusalLog::Json: {topic: {reason: count}}.
  nlohmann::json refused_writers;  ///< transport::RefusalLog::WritersJson, per writer.
  /// The fault injector's counters (transport::FaultInjector::CountersJson); null: none.
  nlohmann::json injection;
  bool operator==(const PairSummary&) const = default;
};

// ---------------------------------------------------------------------------------------------
// coordinator.json

/// coordinator.json `epochs[i]`: a gain epoch the coordinator published.
struct GainEpochSummary {
  uint32_t epoch = 0;
  std::vector<int> stations;      ///< The 1-based stations with gains in this epoch.
  int64_t activation_step = 0;    ///< The plant step from which it applies.
  std::string reason;             ///< Why it was published (prose).
  std::string method;             ///< How its gains were found.
  bool certified = false;         ///< Theorem 2.1 holds for them.
  double design_ms = 0.0;         ///< Time taken to design them [ms].
  int64_t published_wall_ns = 0;  ///< CLOCK_REALTIME of the publication [ns].
  bool operator==(const GainEpochSummary&) const = default;
};

/// coordinator.json `detections[i]`: a node the coordinator saw fail or come back.
struct NodeDetectionSummary {
  std::string node;        ///< The node's name.
  std::string event;       ///< "liveliness_lost", "failed" or "back".
  int64_t plant_step = 0;  ///< The plant's last reported step then (-1: none yet).
  int64_t wall_ns = 0;     ///< CLOCK_REALTIME of the detection [ns].
  bool operator==(const NodeDetectionSummary&) const = default;
};

/// coordinator.json: what the coordinator wrote when it stopped.
struct CoordinatorSummary {
  std::vector<GainEpochSummary> epochs;
  std::vector<NodeDetectionSummary> detections;
  uint64_t contingencies_precomputed = 0;  ///< Gain sets designed ahead for one lost pair.
  nlohmann::json refused;                  ///< transport::RefusalLog::Json.
  nlohmann::json refused_writers;          ///< transport::RefusalLog::WritersJson.
  double contingencies_ms = 0.0;           ///< Time taken to design them [ms].
  double status_lease_s = 0.0;             ///< Liveliness lease of the status topic [s].
  bool operator==(const CoordinatorSummary&) const = default;
};

// ---------------------------------------------------------------------------------------------
// Serialisation (ADL: nlohmann::json j = summary; summary = j.get<PlantSummary>()).
// from_json throws SummaryKeyError for a missing key or a value of the wrong type.

void to_json(nlohmann::json& j, const TrajectoryFileSummary& s);
void from_json(const nlohmann::json& j, TrajectoryFileSummary& s);
void to_json(nlohmann::json& j, const CommandEpochSummary& s);
void from_json(const nlohmann::json& j, CommandEpochSummary& s);
void to_json(nlohmann::json& j, const CommandEventSummary& s);
void from_json(const nlohmann::json& j, CommandEventSummary& s);
void to_json(nlohmann::json& j, const CommandCountsSummary& s);
void from_json(const nlohmann::json& j, CommandCountsSummary& s);
void to_json(nlohmann::json& j, const InterlockSummary& s);
void from_json(const nlohmann::json& j, InterlockSummary& s);
void to_json(nlohmann::json& j, const StepWindowSummary& s);
void from_json(const nlohmann::json& j, StepWindowSummary& s);
void to_json(nlohmann::json& j, const CommandValidationSummary& s);
void from_json(const nlohmann::json& j, CommandValidationSummary& s);
void to_json(nlohmann::json& j, const ScheduleSummary& s);
void from_json(const nlohmann::json& j, ScheduleSummary& s);
void to_json(nlohmann::json& j, const PlantSummary& s);
void from_json(const nlohmann::json& j, PlantSummary& s);
void to_json(nlohmann::json& j, const PairTermsSummary& s);
void from_json(const nlohmann::json& j, PairTermsSummary& s);
void to_json(nlohmann::json& j, const PairCountsSummary& s);
void from_json(const nlohmann::json& j, PairCountsSummary& s);
void to_json(nlohmann::json& j, const PairSummary& s);
void from_json(const nlohmann::json& j, PairSummary& s);
void to_json(nlohmann::json& j, const GainEpochSummary& s);
void from_json(const nlohmann::json& j, GainEpochSummary& s);
void to_json(nlohmann::json& j, const NodeDetectionSummary& s);
void from_json(const nlohmann::json& j, NodeDetectionSummary& s);
void to_json(nlohmann::json& j, const CoordinatorSummary& s);
void from_json(const nlohmann::json& j, CoordinatorSummary& s);

/// `v` as JSON: its value, or null.
template <typename T>
nlohmann::json NullableJson(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

/// sa-<station>.json `listens_to` (and report.json `network.pairs[i].listens_to`): the
/// stations, or "all" for nullopt.
nlohmann::json ListensToJson(const std::optional<std::vector<int>>& listens_to);

// ---------------------------------------------------------------------------------------------
// Files

/// Writes `summary` to `file` as the nodes always have: dump(2) and a newline (a failed write
/// is not reported, as before: the reader then finds the file missing or damaged).
void WriteSummary(const std::filesystem::path& file, const nlohmann::json& summary);

/// plant.json read once. @throws SummaryError naming the file, the key and what was expected
/// (unreadable, not JSON, a key missing or of the wrong type), pointing at plant.log.
PlantSummary ReadPlantSummary(const std::filesystem::path& file);
/// sa-<station>.json read once. @throws SummaryError as ReadPlantSummary (sa-<station>.log).
PairSummary ReadPairSummary(const std::filesystem::path& file);
/// coordinator.json read once. @throws SummaryError as ReadPlantSummary (coordinator.log).
CoordinatorSummary ReadCoordinatorSummary(const std::filesystem::path& file);

}  // namespace dofc::nodes
