#include "testbed/run_reporter.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <utility>

#include "design/design_command.hpp"
#include "recorder/recorder_launch.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/run_analysis.hpp"
#include "testbed/run_report.hpp"
#include "transport/node_names.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// report.json `nodes` (and `unplanned_exits`): name, pid, exit code of each.
json NodesJson(const std::vector<ProcessGroup::Child>& children) {
  json nodes = json::array();
  for (const auto& c : children) {
    nodes.push_back({{"name", c.name}, {"pid", c.pid}, {"exit_code", c.exit_code}});
  }
  return nodes;
}

}  // namespace

std::vector<ProcessGroup::Child> UnplannedDeaths(const std::vector<ProcessGroup::Child>& children,
                                                 const json& crash_events,
                                                 const std::vector<pid_t>& stopped) {
  std::map<std::string, int> planned;
  for (const auto& e : crash_events) {
    if (e.value("event", "") == "crash" && e.value("sent", false)) ++planned[e["node"]];
  }
  std::vector<ProcessGroup::Child> deaths;
  for (const auto& c : children) {
    if (planned[c.name]-- > 0) continue;
    if (c.exit_code <= 0) continue;
    if (std::find(stopped.begin(), stopped.end(), c.pid) != stopped.end()) continue;
    deaths.push_back(c);
  }
  return deaths;
}

std::vector<ProcessGroup::Child> UnplannedFailures(const std::vector<ProcessGroup::Child>& deaths,
                                                   bool interrupted, bool disk_full) {
  std::vector<ProcessGroup::Child> failures;
  if (interrupted) return failures;
  for (const auto& c : deaths) {
    const bool plant_stop =
        c.name == transport::kPlantNode && (c.exit_code == kExitInterlocked || disk_full);
    if (!plant_stop) failures.push_back(c);
  }
  return failures;
}

bool PlantFailedWithoutOutputs(bool outputs, bool interrupted, bool disk_full, int plant_exit) {
  return !outputs ||
         (!interrupted && !disk_full && plant_exit != kExitOk && plant_exit != kExitInterlocked);
}

int VerdictExitCode(bool disk_full, bool interrupted, const std::string& observed,
                    int interrupt_exit) {
  return disk_full                                             ? kExitFailure
         : interrupted || observed == "interrupted"            ? interrupt_exit
         : observed == "diverged" || observed == "interlocked" ? kExitInterlocked
                                                               : kExitOk;
}

json FaultWindows(const transport::FaultPlan& plan) {
  json windows = json::array();
  for (const auto& r : plan.rules) {
    if (r.start_s > 0 || std::isfinite(r.end_s)) {
      windows.push_back({{"what", fmt::format("rule {}", r.origin)},
                         {"start_s", r.start_s},
                         {"end_s", std::isfinite(r.end_s) ? json(r.end_s) : json(nullptr)}});
    }
  }
  for (const auto& p : plan.partitions) {
    windows.push_back({{"what", fmt::format("partition {}", fmt::join(p.nodes, ","))},
                       {"start_s", p.start_s},
                       {"end_s", p.end_s}});
  }
  return windows;
}

RunReporter::RunReporter(const LauncherOptions& o, const RunModel& model, const LaunchPlan& launch,
                         const RunHosts& hosts, const json& described,
                         const std::atomic<int>& signal)
    : o_(o),
      model_(model),
      launch_(launch),
      hosts_(hosts),
      described_(described),
      signal_(signal) {}

int RunReporter::InterruptExit() const {
  return signal_.load() == SIGTERM ? kExitSigterm : kExitSigint;
}

// The plant left no outputs: report.json with the nodes and the verdict only.
int RunReporter::ReportFailedStart(const RunSupervisor& supervisor, bool interrupted,
                                   bool timed_out, int plant_exit) {
  std::cerr << fmt::format("dofc testbed: error: the plant exited with {} (see {}/plant.log)\n",
                           plant_exit, launch_.out.string());
  json failed = {{"nodes", NodesJson(supervisor.group().children())}};
  Verdict v;
  v.predicted_stable = model_.design.certificate.stable && launch_.predicted.stable();
  v.observed = interrupted ? "interrupted" : "not_started";
  v.reason = timed_out ? fmt::format(
                             "the time limit of {:g} s (--time-limit) passed and the plant, "
                             "stopped, wrote no plant.json; `dofc report {}` judges whatever "
                             "trajectory.csv holds",
                             supervisor.time_limit_s(), launch_.out.string())
             : interrupted
                 ? "interrupted before the plant wrote its outputs"
                 : fmt::format("the plant exited with {} without its outputs", plant_exit);
  failed["verdict"] = v.ToJson();
  std::ofstream(launch_.out / "report.json") << failed.dump(2) << '\n';
  return interrupted && !timed_out ? InterruptExit() : kExitFailure;
}

int RunReporter::Report(const RunSupervisor& supervisor, RunSupervisor::End end,
                        Progress& progress) {
  // A time-out stopped the plant as a signal does: the report is of what ran before.
  const bool timed_out = end == RunSupervisor::End::kTimedOut;
  const bool interrupted = end != RunSupervisor::End::kPlantExited;
  const fs::path& out = launch_.out;
  const int plant_exit = supervisor.plant_exit_code();
  const fs::path plant_json = out / transport::SummaryFileName(transport::kPlantNode);
  const bool outputs = fs::exists(out / "trajectory.csv") && fs::exists(plant_json);
  // plant.json read once, for what follows, the report and report.html.
  std::optional<PlantSummary> plant;
  std::string plant_damage;
  if (outputs) {
    try {
      plant = ReadPlantSummary(plant_json);
    } catch (const SummaryError& e) {
      plant_damage = e.what();
    }
  }
  // A plant stopped by a full disk wrote its outputs (whole rows): report what is there.
  const bool disk_full = plant && plant->stop_reason.has_value();
  if (PlantFailedWithoutOutputs(outputs, interrupted, disk_full, plant_exit)) {
    return ReportFailedStart(supervisor, interrupted, timed_out, plant_exit);
  }
  // Outputs, but a damaged plant.json: nothing to report from.
  if (!plant) throw SummaryError(plant_damage);
  progress.Finish(static_cast<int64_t>(plant->steps));
  TrajectoryDigest trajectory = ReadRunTrajectory(out, progress);
  json report =
      RunReport(model_, out, plant, trajectory, NodesJson(supervisor.group().children()),
                launch_.plan, launch_.predicted, launch_.delays, interrupted, progress, signal_);
  report["recording"] = recorder::RecordingReport(out.string(), launch_.recording);
  report["faults"] = supervisor.crash_events();
  for (const auto& e : supervisor.cut_events()) report["faults"].push_back(e);
  report["hosts"] = hosts_.Report(described_);
  report["secure"] = hosts_.secure();
  report["security"] = {{"enabled", hosts_.secure()},
                        {"participants", plant->security},
                        {"command_authority", plant->command_authority}};
  report["design"] = {{"added_damping", model_.problem.added_damping},
                      {"rate_diag", model_.problem.rate_diag},
                      {"displacement_diag", model_.problem.displacement_diag}};
  report["fault_windows"] = FaultWindows(launch_.plan);
  report["html"] = (out / "report.html").string();
  // The plant's interlock exit (4) is the verdict's business; an interrupted run stopped all.
  const std::vector<ProcessGroup::Child> deaths =
      UnplannedFailures(UnplannedDeaths(supervisor.group().children(), supervisor.crash_events(),
                                        supervisor.stopped()),
                        interrupted, disk_full);
  report["unplanned_exits"] = NodesJson(deaths);
  json& verdict = report["verdict"];
  if (timed_out && verdict["observed"] == "interrupted" && !plant->stop_reason) {
    verdict["reason"] = fmt::format(
        "the time limit of {:g} s (--time-limit) passed after {} of {} steps; the plant was "
        "stopped, then the other nodes",
        supervisor.time_limit_s(), plant->steps, model_.steps());
  }
  std::ofstream(out / "report.json") << report.dump(2) << '\n';
  if (!interrupted) progress.Note("report: writing report.html");
  WriteRunHtml(report, plant, out, std::move(trajectory));
  int exit_code = VerdictExitCode(disk_full, interrupted, verdict["observed"].get<std::string>(),
                                  InterruptExit());
  // Not the user's interrupt: the run failed to finish (unless it diverged first).
  if (timed_out && exit_code != kExitInterlocked) exit_code = kExitFailure;
  if (exit_code != kExitOk) {
    std::cerr << fmt::format("dofc testbed: {}: {} (exit {})\n",
                             verdict["observed"].get<std::string>(),
                             verdict["reason"].get<std::string>(), exit_code);
  }
  for (const auto& c : deaths) {
    std::cerr << fmt::format(
        "dofc testbed: error: {} (pid {}) exited with {} and no crash rule "
        "planned it (see {}/{}.log)\n",
        c.name, c.pid, c.exit_code, out.string(), c.name);
  }
  // A node's unplanned death fails the run (1) unless the verdict already does (4, 130, 143).
  if (!deaths.empty() && exit_code == kExitOk) exit_code = kExitFailure;
  if (o_.quiet) return exit_code;
  std::cout << RunSummaryText(report, out / "report.json");
  return exit_code;
}

}  // namespace dofc::nodes
