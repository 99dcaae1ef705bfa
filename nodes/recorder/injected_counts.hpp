#pragma once
// What fault injection dropped on purpose, by topic, from the nodes' summary files of a run
// directory. Header-only: used by the recorder (dofc_recorder) and by the launcher's report
// (recorder_launch.cc, compiled into dofc_testbed).

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "transport/node_names.hpp"

namespace dofc::recorder {

/// Sum of the numeric leaves of a JSON value (a count or an object/array of counts).
inline uint64_t SumCounts(const nlohmann::json& j) {
  if (j.is_number_integer() || j.is_number_unsigned()) {
    return j.get<int64_t>() > 0 ? static_cast<uint64_t>(j.get<int64_t>()) : 0;
  }
  uint64_t s = 0;
  if (j.is_structured()) {
    for (const auto& v : j) s += SumCounts(v);
  }
  return s;
}

/// Injected drops by topic.
struct InjectedCounts {
  std::map<std::string, uint64_t> by_topic;
  /// "from plant.json sa-2.json …", or "none found in the nodes' summaries: 0 assumed".
  std::string source;
};

/// Reads plant.json, coordinator.json and sa-*.json in `dir`: key "injection" {"links":
/// [{"topic", "dropped": n or {kind: n}}]} (lib/transport's FaultInjector::CountersJson) or
/// "injected" {topic: n}. Files that do not parse (still being written) are skipped.
inline InjectedCounts ReadInjectedCounts(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  InjectedCounts out;
  std::vector<std::string> sources;
  std::error_code ec;
  if (!dir.empty() && fs::is_directory(dir, ec)) {
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      // <node>.json of the plant, the coordinator and the pairs.
      const std::string name = entry.path().filename().string();
      const std::string node = entry.path().stem().string();
      if (entry.path().extension() != ".json" ||
          !(node == transport::kPlantNode || node == transport::kCoordinatorNode ||
            node.rfind(transport::kPairNodePrefix, 0) == 0)) {
        continue;
      }
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(std::ifstream(entry.path()));
      } catch (const nlohmann::json::exception&) {
        continue;
      }
      if (j.contains("injection") && j["injection"].contains("links")) {
        for (const auto& l : j["injection"]["links"]) {
          if (l.contains("dropped")) out.by_topic[l.value("topic", "")] += SumCounts(l["dropped"]);
        }
        sources.push_back(name);
      } else if (j.contains("injected") && j["injected"].is_object()) {
        for (const auto& [t, v] : j["injected"].items()) out.by_topic[t] += SumCounts(v);
        sources.push_back(name);
      }
    }
  }
  std::sort(sources.begin(), sources.end());
  out.source = sources.empty() ? "none found in the nodes' summaries: 0 assumed" : "from";
  for (const auto& f : sources) out.source += " " + f;
  return out;
}

}  // namespace dofc::recorder
