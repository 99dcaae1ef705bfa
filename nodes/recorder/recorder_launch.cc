#include "recorder/recorder_launch.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>

#include "recorder/injected_counts.hpp"
#include "transport/node_names.hpp"

namespace dofc::recorder {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

}  // namespace

bool SpawnRecorder(nodes::ProcessGroup& group, const std::string& self, const std::string& out,
                   const std::vector<std::string>& join, size_t pairs,
                   const RecorderLaunchConfig& c) {
  if (c.disabled) return false;
  std::vector<std::string> argv = {self,
                                   "record",
                                   "--join",
                                   out,
                                   "--out",
                                   (fs::path(out) / "recording.mcap").string(),
                                   "--expect-pairs",
                                   std::to_string(pairs),
                                   "--encoding",
                                   c.encoding.empty() ? "protobuf" : c.encoding,
                                   "--compression",
                                   c.compression.empty() ? "zstd" : c.compression};
  if (!c.topics.empty()) {
    std::string t;
    for (const auto& s : c.topics) t += (t.empty() ? "" : ",") + s;
    argv.insert(argv.end(), {"--topics", t});
  }
  if (c.split_size_mb > 0)
    argv.insert(argv.end(), {"--split-size", fmt::format("{}", c.split_size_mb)});
  if (c.chunk_kb > 0) argv.insert(argv.end(), {"--chunk-kb", fmt::format("{}", c.chunk_kb)});
  if (c.chunk_ms > 0) argv.insert(argv.end(), {"--chunk-ms", fmt::format("{}", c.chunk_ms)});
  if (c.split_duration_s > 0) {
    argv.insert(argv.end(), {"--split-duration", fmt::format("{}", c.split_duration_s)});
  }
  for (size_t i = 0; i < join.size(); ++i) {
    if ((join[i] == "--domain" || join[i] == "--partition" || join[i] == "--interface" ||
         join[i] == "--peers" || join[i] == "--secure") &&
        i + 1 < join.size()) {
      argv.insert(argv.end(), {join[i], join[i + 1]});
      ++i;
    } else if (join[i] == "--all-interfaces") {
      argv.push_back(join[i]);
    }
  }
  group.Spawn(transport::kRecorderNode, argv,
              (fs::path(out) / fmt::format("{}.log", transport::kRecorderNode)).string());
  return true;
}

json RecordingReport(const std::string& out, const RecorderLaunchConfig& c) {
  if (c.disabled) return {{"disabled", true}};
  const fs::path sidecar = fs::path(out) / "recording.json";
  json s;
  try {
    s = json::parse(std::ifstream(sidecar));
  } catch (const json::exception& e) {
    return {{"file", (fs::path(out) / "recording.mcap").string()},
            {"error", fmt::format("no readable {} ({}); see {}/recorder.log", sidecar.string(),
                                  e.what(), out)}};
  }
  // Injected drops by topic, from the nodes' final summaries.
  const InjectedCounts inj_counts = ReadInjectedCounts(out);
  const std::string& from = inj_counts.source;
  json totals = {{"received", 0}, {"written", 0},  {"lost_in_dds", 0}, {"dropped_by_recorder", 0},
                 {"injected", 0}, {"step_gaps", 0}};
  for (auto& [topic, t] : s["topics"].items()) {
    const auto it = inj_counts.by_topic.find(topic);
    const uint64_t inj = it == inj_counts.by_topic.end() ? 0 : it->second;
    t["injected"] = inj;
    for (auto& [k, v] : totals.items()) v = v.get<uint64_t>() + t.value(k, uint64_t{0});
  }
  s["totals"] = totals;
  s["injected_source"] = from;
  std::ofstream(sidecar) << s.dump(2) << '\n';
  json report = {{"file", s.value("file", "")},
                 {"files", s.value("files", json::array())},
                 {"encoding", s.value("encoding", "")},
                 {"compression", s.value("compression", "")},
                 {"stopped_by", s.value("stopped_by", "")},
                 {"totals", totals},
                 {"injected_source", from},
                 {"topics", json::object()}};
  for (const auto& [topic, t] : s["topics"].items()) {
    report["topics"][topic] = {{"messages", t.value("written", uint64_t{0})},
                               {"lost_in_dds", t["lost_in_dds"]},
                               {"dropped_by_recorder", t.value("dropped_by_recorder", uint64_t{0})},
                               {"injected", t["injected"]},
                               {"step_gaps", t.value("step_gaps", uint64_t{0})}};
  }
  return report;
}

}  // namespace dofc::recorder
