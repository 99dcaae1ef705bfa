#include "testbed/output_estimate.hpp"

#include <algorithm>
#include <string>

#include "testbed/trajectory_stream.hpp"
#include "transport/topic_names.hpp"

namespace dofc::nodes {
namespace {

using nlohmann::json;

// An MCAP message record (opcode, length, channel, sequence, two times) and its message index
// entry.
constexpr uint64_t kMcapMessageOverheadBytes = 31 + 16;
// A protobuf sample of the small per-station topics (station, steps, times, one or two doubles).
constexpr uint64_t kSmallMessageBytes = 64;

bool Recorded(const recorder::RecorderLaunchConfig& r, const std::string& topic) {
  return r.topics.empty() || std::find(r.topics.begin(), r.topics.end(), topic) != r.topics.end();
}

}  // namespace

json EstimateOutputs(const RunModel& model, const recorder::RecorderLaunchConfig& recording) {
  const auto modes = static_cast<uint64_t>(model.design.basis.omega_rad_s.size());
  const auto pairs = static_cast<uint64_t>(model.design.stations.size());
  const auto rows = static_cast<uint64_t>(model.steps() + 1);
  // The plant's modes are the model's; its live plant may simulate fewer (never more).
  const uint64_t header =
      TrajectoryStream::Header(static_cast<Eigen::Index>(modes), static_cast<Eigen::Index>(pairs))
          .size();
  const uint64_t cells = 2 + 2 * modes + pairs;
  // %.17g averages ~22 characters a value with its comma (measured: 20-24); the step its digits.
  const auto step_digits = static_cast<uint64_t>(std::to_string(rows).size());
  uint64_t expected = header + rows * (cells * 22 + step_digits + 1);
  uint64_t upper = header + rows * TrajectoryStream::MaxRowBytes(static_cast<Eigen::Index>(modes),
                                                                 static_cast<Eigen::Index>(pairs));
  if (model.trajectory_max_bytes > 0) {
    expected = std::min(expected, model.trajectory_max_bytes);
    upper = std::min(upper, model.trajectory_max_bytes);
  }
  json out = {{"trajectory_csv",
               {{"rows", rows},
                {"expected_bytes", expected},
                {"upper_bound_bytes", upper},
                {"max_bytes", model.trajectory_max_bytes > 0 ? json(model.trajectory_max_bytes)
                                                             : json(nullptr)}}}};
  uint64_t total = upper;
  if (recording.disabled) {
    out["recording"] = nullptr;
    out["recording_note"] = "recording { disabled: true }";
  } else {
    const auto steps = static_cast<uint64_t>(model.steps());
    uint64_t per_step = 0;
    for (const char* t :
         {transport::kSensorTopic, transport::kMeasurementTopic, transport::kCommandTopic}) {
      if (Recorded(recording, t))
        per_step += pairs * (kSmallMessageBytes + kMcapMessageOverheadBytes);
    }
    if (Recorded(recording, transport::kPlantStateTopic)) {
      per_step += 48 + 8 * (2 * modes + pairs) + kMcapMessageOverheadBytes;
    }
    const uint64_t bytes = steps * per_step;
    out["recording"] = {{"uncompressed_upper_bound_bytes", bytes},
                        {"compression", recording.compression},
                        {"split_size_mb", recording.split_size_mb}};
    total += bytes;
  }
  out["total_upper_bound_bytes"] = total;
  out["definition"] =
      "bytes before the run: trajectory.csv from its row count and cell widths (capped by "
      "trajectory.max_size_mb), the recording uncompressed (compression only lowers it); "
      "report.json gives the sizes written";
  return out;
}

}  // namespace dofc::nodes
