#include "testbed/report_command.hpp"

#include <fmt/format.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "design/design_command.hpp"
#include "design/sampled_data.hpp"
#include "model/input_error.hpp"
#include "recorder/recorder_launch.hpp"
#include "testbed/node_common.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/run_report.hpp"
#include "transport/node_names.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json ReadJson(const fs::path& path) {
  std::ifstream f(path);
  if (!f) {
    throw model::InputError(fmt::format(
        "{}: not found: not a testbed run directory ('dofc testbed run --out DIR' writes it "
        "before any node starts)",
        path.string()));
  }
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    throw model::InputError(fmt::format("{}: not JSON ({}); expected the file the launcher wrote",
                                        path.string(), e.what()));
  }
}

// nodes.json (name, pid), with the exit codes of an earlier report.json of the same pids.
json NodesOf(const fs::path& out, const json& prior) {
  json nodes = json::array();
  if (!fs::exists(out / "nodes.json")) return nodes;
  for (const auto& n : ReadJson(out / "nodes.json")) {
    json exit_code = nullptr;
    for (const auto& p : prior.value("nodes", json::array())) {
      if (p.value("pid", -1) == n.value("pid", -2)) exit_code = p.value("exit_code", json());
    }
    nodes.push_back({{"name", n["name"]}, {"pid", n["pid"]}, {"exit_code", exit_code}});
  }
  return nodes;
}

}  // namespace

int RebuildReport(const std::string& dir, bool quiet) {
  const fs::path out(dir);
  const json run = ReadJson(out / "run.json");
  std::string scenario = run.value("scenario", std::string());
  if (scenario.empty() || !fs::exists(scenario)) scenario = (out / "scenario.pbtxt").string();
  if (!fs::exists(out / "trajectory.csv")) {
    throw model::InputError(fmt::format(
        "{}: not found: the plant never started its loop, so there is nothing to report (see "
        "{}/plant.log)",
        (out / "trajectory.csv").string(), dir));
  }
  const RunModel model =
      LoadRunModel(scenario, run.value("mode", std::string()), run.value("rate_hz", 0.0),
                   run.value("duration_s", 0.0), PlantCheck::kSkip);
  // The launcher's report, if it wrote one: node exit codes and its fault events come from it.
  json prior = json::object();
  if (fs::exists(out / "report.json")) {
    try {
      prior = json::parse(std::ifstream(out / "report.json"));
    } catch (const json::exception&) {
    }
  }
  const bool complete_prior = prior.contains("modes");
  const transport::FaultPlan plan = fs::exists(out / "faults.json")
                                        ? transport::LoadFaultPlan((out / "faults.json").string())
                                        : model.network.plan;
  const Eigen::MatrixXi delays = LoopDelays(plan, model.design.stations, /*ignore_random=*/true);
  const design::SampledPrediction predicted = design::PredictSampledLoop(
      model.MakePlant(), model.design.gains, delays, model.max_age_steps());
  // plant.json read once (none: the plant was killed with the launcher).
  std::optional<PlantSummary> plant;
  const fs::path plant_json = out / transport::SummaryFileName(transport::kPlantNode);
  if (fs::exists(plant_json)) {
    try {
      plant = ReadPlantSummary(plant_json);
    } catch (const SummaryError& e) {
      throw model::InputError(e.what());
    }
  }
  const bool interrupted = plant ? plant->interrupted : true;
  Progress progress(stderr, Progress::Verbosity::kQuiet, model.problem.structure.name,
                    model.steps(), model.rate_hz);
  const std::atomic<int> no_signal{0};
  TrajectoryDigest trajectory = ReadRunTrajectory(out, progress);
  json report = RunReport(model, out, plant, trajectory, NodesOf(out, prior), plan, predicted,
                          delays, interrupted, progress, no_signal);
  const recorder::RecorderLaunchConfig recording =
      recorder::RecorderConfigFrom(scenario::LoadScenario(scenario).proto().recording());
  report["recording"] = recorder::RecordingReport(out.string(), recording);
  for (const char* key :
       {"faults", "hosts", "secure", "security", "design", "fault_windows", "unplanned_exits"}) {
    if (prior.contains(key)) report[key] = prior[key];
  }
  report["rebuilt"] = {
      {"by", "dofc report"},
      {"launcher_report", complete_prior ? "present" : "absent"},
      {"note", complete_prior
                   ? "node exit codes, fault events and hosts from the launcher's report.json"
                   : "the launcher wrote no report (killed?): node exit codes, its fault "
                     "events and hosts are unknown (null)"}};
  report["html"] = (out / "report.html").string();
  std::ofstream(out / "report.json") << report.dump(2) << '\n';
  WriteRunHtml(report, plant, out, std::move(trajectory));
  const json& verdict = report["verdict"];
  const std::string observed = verdict.value("observed", std::string("?"));
  const int exit_code = observed == "interrupted" || observed == "not_started" ? kExitFailure
                        : observed == "diverged" || observed == "interlocked"  ? kExitInterlocked
                                                                               : kExitOk;
  if (exit_code != kExitOk) {
    std::cerr << fmt::format("dofc report: {}: {}\n", observed,
                             verdict.value("reason", std::string()));
  }
  if (!quiet) std::cout << RunSummaryText(report, out / "report.json");
  return exit_code;
}

}  // namespace dofc::nodes
