#pragma once

#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "design/sampled_data.hpp"
#include "testbed/process_group.hpp"
#include "testbed/progress.hpp"
#include "testbed/run_model.hpp"
#include "testbed/trajectory_digest.hpp"
#include "transport/fault_plan.hpp"

namespace dofc::nodes {

/// report.json of a finished (or interrupted) run from the files in `out` (plant.json,
/// sa-<i>.json, coordinator.json), `trajectory` (its trajectory.csv) and the processes `nodes`
/// (report.json `nodes`: name, pid, exit_code): modes predicted
/// (`predicted`, the sampled loop with the run's constant `delays`) and measured
/// (MeasureModes), verdict (JudgeRun), energy, loop counters, network (injection, refusals,
/// data age), certificate, epochs. Phases are announced on `progress`; when `signal` becomes
/// non-zero the measurement is skipped and the verdict says interrupted.
/// Without plant.json (the plant killed) the verdict is "interrupted" with what trajectory.csv
/// holds and the loop's counters are null. trajectory.csv is read as a stream in bounded memory
/// (TrajectoryDigest).
/// @throws nlohmann::json::exception, std::runtime_error if plant.json or trajectory.csv is
///   unreadable.
nlohmann::json RunReport(const RunModel& model, const std::filesystem::path& out,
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

/// Whether plant.json in `out` says the plant stopped the run early on its own (`stop_reason`:
/// "disk full", "trajectory write failed"); false when there is no readable plant.json.
bool PlantStoppedEarly(const std::filesystem::path& out);

/// report.html from `report`, plant.json in `out` and the trajectory's digest (its series).
void WriteRunHtml(const nlohmann::json& report, const std::filesystem::path& out,
                  TrajectoryDigest trajectory);

/// trajectory.csv of `out` read once for RunReport and WriteRunHtml (TrajectoryDigest::Read with
/// the figures' series), announced on `progress`.
TrajectoryDigest ReadRunTrajectory(const std::filesystem::path& out, const Progress& progress);

}  // namespace dofc::nodes
