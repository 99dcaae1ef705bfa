#pragma once

#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "design/sampled_data.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/process_group.hpp"
#include "testbed/progress.hpp"
#include "testbed/run_model.hpp"
#include "testbed/trajectory_digest.hpp"
#include "transport/fault_plan.hpp"

namespace dofc::nodes {

/// report.json of a finished (or interrupted) run from the plant's summary `plant` (plant.json
/// read once by the caller; nullopt when the plant wrote none), the files in `out`
/// (sa-<i>.json, coordinator.json), `trajectory` (its trajectory.csv) and the processes `nodes`
/// (report.json `nodes`: name, pid, exit_code): modes predicted
/// (`predicted`, the sampled loop with the run's constant `delays`) and measured
/// (MeasureModes), verdict (JudgeRun), energy, loop counters, network (injection, refusals,
/// data age), certificate, epochs. Phases are announced on `progress`; when `signal` becomes
/// non-zero the measurement is skipped and the verdict says interrupted.
/// Without plant.json (the plant killed) the verdict is "interrupted" with what trajectory.csv
/// holds and the loop's counters are null. A damaged sa-<i>.json gives its pair an `error`, a
/// damaged coordinator.json is left out. trajectory.csv is read as a stream in bounded memory
/// (TrajectoryDigest).
nlohmann::json RunReport(const RunModel& model, const std::filesystem::path& out,
                         const std::optional<PlantSummary>& plant,
                         const TrajectoryDigest& trajectory, const nlohmann::json& nodes,
                         const transport::FaultPlan& plan,
                         const design::SampledPrediction& predicted, const Eigen::MatrixXi& delays,
                         bool interrupted, const Progress& progress,
                         const std::atomic<int>& signal);

/// The summary `dofc testbed run` prints at the end: verdict, steps, energy, latency p50/p99
/// ("n/a" without a sample; the commands' age in steps then, if known), late / missing counts,
/// the report's path, then one line per mode (predicted and measured damping, "n/a" with the
/// reason). Every line fits 80 columns but the mode notes.
std::string RunSummaryText(const nlohmann::json& report, const std::filesystem::path& report_path);

/// report.html from `report`, the plant's summary `plant` (nullopt: none) and the trajectory's
/// digest (its series), written to `out`.
void WriteRunHtml(const nlohmann::json& report, const std::optional<PlantSummary>& plant,
                  const std::filesystem::path& out, TrajectoryDigest trajectory);

/// trajectory.csv of `out` read once for RunReport and WriteRunHtml (TrajectoryDigest::Read with
/// the figures' series), announced on `progress`.
TrajectoryDigest ReadRunTrajectory(const std::filesystem::path& out, const Progress& progress);

}  // namespace dofc::nodes
