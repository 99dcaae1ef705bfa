#pragma once

#include <nlohmann/json.hpp>

#include "recorder/recorder_launch.hpp"
#include "testbed/run_model.hpp"

namespace dofc::nodes {

/// run.json `expected_output`, before anything starts: the bytes the run's files will take.
///  - trajectory_csv: rows = steps + 1 of TrajectoryStream's columns; `expected_bytes` at 22
///    characters a value with its comma (what %.17g writes on average), `upper_bound_bytes` at the
///    widest cell; both limited by the scenario's cap (`trajectory { max_size_mb }`, `max_bytes`).
///  - recording: the uncompressed MCAP size (message records, their index entries, protobuf
///    bodies of the recorded topics' per-step messages; statuses and gains left out as small);
///    compression makes the file smaller by a factor the data decide, so this is a bound, not a
///    prediction; null when the recording is off.
///  - total_upper_bound_bytes: their sum.
nlohmann::json EstimateOutputs(const RunModel& model,
                               const recorder::RecorderLaunchConfig& recording);

}  // namespace dofc::nodes
