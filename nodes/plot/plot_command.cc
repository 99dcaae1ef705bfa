#include "plot/plot_command.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "model/input_error.hpp"
#include "recorder/bag_export.hpp"
#include "report/html_report.hpp"
#include "transport/topic_names.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The messages of `topic` as JSON objects (via dofc bag export), or an empty array with the
// reason in `missing` when the file does not have the topic.
json Messages(const std::string& file, const std::string& topic, const fs::path& scratch,
              std::vector<std::string>& missing) {
  const fs::path out = scratch / (fs::path(topic).filename().string() + ".json");
  try {
    recorder::RunBagExport(file, topic, /*json=*/true, out.string(), /*quiet=*/true);
  } catch (const model::InputError& e) {
    missing.push_back(fmt::format("{}: {}", topic, e.what()));
    return json::array();
  }
  return json::parse(std::ifstream(out));
}

}  // namespace

int RunPlot(const std::string& file, const std::string& out_dir) {
  const fs::path dir = out_dir.empty() ? fs::path(file).parent_path() : fs::path(out_dir);
  fs::create_directories(dir.empty() ? fs::path(".") : dir);
  const fs::path scratch = fs::temp_directory_path() / fmt::format("dofc-plot-{}", ::getpid());
  fs::create_directories(scratch);
  std::vector<std::string> missing;
  const json states = Messages(file, transport::kPlantStateTopic, scratch, missing);
  const json commands = Messages(file, transport::kCommandTopic, scratch, missing);
  const json gains = Messages(file, transport::kGainTopic, scratch, missing);
  fs::remove_all(scratch);

  report::RunData d;
  const std::string energy_key = recorder::ExportedName("energy");
  const std::string modal_key = recorder::ExportedName("modal_displacement");
  const std::string force_key = recorder::ExportedName("force");
  for (const auto& s : states) {
    d.time_s.push_back(s.at("time_s").get<double>());
    d.energy.push_back(s.at(energy_key).get<double>());
    const auto& x = s.at(modal_key);
    const auto& f = s.at(force_key);
    if (d.modal.size() < x.size()) d.modal.resize(x.size());
    if (d.force.size() < f.size()) d.force.resize(f.size());
    for (size_t i = 0; i < x.size(); ++i) d.modal[i].push_back(x[i].get<double>());
    for (size_t i = 0; i < f.size(); ++i) d.force[i].push_back(f[i].get<double>());
  }
  // Latency (pair published - plant sampled, one clock) and age of every command.
  std::vector<double> latency_us;
  std::vector<uint64_t> age;
  std::vector<int> stations;
  for (const auto& c : commands) {
    latency_us.push_back(static_cast<double>(c["source_time_ns"].get<int64_t>() -
                                             c["sample_time_ns"].get<int64_t>()) /
                         1e3);
    const int64_t a = c["step"].get<int64_t>() - c["sample_step"].get<int64_t>();
    if (a >= 0 && c["sample_step"].get<int64_t>() >= 0) {
      if (age.size() <= static_cast<size_t>(a)) age.resize(static_cast<size_t>(a) + 1, 0);
      ++age[static_cast<size_t>(a)];
    }
    const int st = c["station"].get<int>();
    if (std::find(stations.begin(), stations.end(), st) == stations.end()) stations.push_back(st);
  }
  std::sort(stations.begin(), stations.end());
  const json latency = report::HistogramJson(latency_us);
  json epochs = json::array();
  for (const auto& g : gains) {
    const auto e = g["epoch"].get<int64_t>();
    bool seen = false;
    for (const auto& x : epochs) seen = seen || x["epoch"].get<int64_t>() == e;
    if (!seen) {
      epochs.push_back({{"epoch", e}, {"first_step", g["activation_step"]},
                        {"stations", g["stations"]}});
    }
  }
  const double rate = d.time_s.size() > 1 ? 1.0 / (d.time_s[1] - d.time_s[0]) : 0.0;
  // p50 / p99 / max of the recorded latencies (null without a sample: the report says n/a).
  std::vector<double> sorted = latency_us;
  std::sort(sorted.begin(), sorted.end());
  auto quantile = [&sorted](double q) -> json {
    if (sorted.empty()) return nullptr;
    const auto at = static_cast<size_t>(std::ceil(q * static_cast<double>(sorted.size())));
    return sorted[std::min(sorted.size() - 1, at > 0 ? at - 1 : 0)];
  };
  d.plant = {{"latency_histogram_us", latency}};
  d.report = {
      {"scenario", fs::path(file).filename().string()},
      {"stations", stations},
      {"certificate", {{"basis", "not in a recording"}}},
      {"loop",
       {{"mode", "recorded"},
        {"rate_hz", rate},
        {"steps", states.size()},
        {"latency_us",
         {{"p50", quantile(0.5)},
          {"p99", quantile(0.99)},
          {"max", sorted.empty() ? json(nullptr) : json(sorted.back())},
          {"samples", sorted.size()}}}}},
      {"energy",
       {{"initial", d.energy.empty() ? 0.0 : d.energy.front()},
        {"final", d.energy.empty() ? 0.0 : d.energy.back()}}},
      {"network", {{"command_age_steps", {{"histogram", age}}}}},
      {"epochs", epochs},
      {"modes_method", missing.empty() ? std::string("figures from the recording ") + file
                                       : fmt::format("figures from the recording {}; not in it: {}",
                                                     file, fmt::join(missing, "; "))}};
  const fs::path html = (dir.empty() ? fs::path(".") : dir) / "plot.html";
  report::WriteHtmlReport(d, html.string());
  std::cout << fmt::format("dofc plot: {} plant states, {} commands, {} epochs -> {}\n",
                           states.size(), commands.size(), epochs.size(), html.string());
  return 0;
}

void AddPlotCommand(CLI::App& app, std::function<int()>& run) {
  auto o = std::make_shared<std::pair<std::string, std::string>>();
  CLI::App* plot = app.add_subcommand(
      "plot", "The report's figures (energy, modes, forces, latency, age, epochs) from any "
              "recording, as plot.html");
  plot->add_option("file", o->first, "Recording (.mcap)")->required()->check(CLI::ExistingFile);
  plot->add_option("--out", o->second, "Directory for plot.html (default: beside the file)");
  plot->callback([&run, o] { run = [o] { return RunPlot(o->first, o->second); }; });
}

}  // namespace dofc::nodes
