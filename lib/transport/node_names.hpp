#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <string_view>

namespace dofc::transport {

/// The names of the testbed's nodes, defined once: they name NodeStatus samples, log and JSON
/// files (`sa-2.log`, `plant.json`), fault-plan links ("plant->sa-2"), crash rules and DDS
/// Security identities. Header-only (fmt), so the scenario layer may use it without DDS.
inline constexpr char kPlantNode[] = "plant";
inline constexpr char kCoordinatorNode[] = "coordinator";
inline constexpr char kRecorderNode[] = "recorder";
inline constexpr char kPairNodePrefix[] = "sa-";
/// The launcher's own participant (`dofc testbed run`: it watches dofc/status and publishes
/// nothing); a DDS Security identity and a transport name, not a node of the run.
inline constexpr char kLauncherNode[] = "launcher";
/// The DDS Security identity of read-only tools (they subscribe to every topic, publish none).
inline constexpr char kObserverIdentity[] = "observer";

/// The node name of the pair at `station` ("sa-<station>").
template <class Station>
std::string PairNodeName(Station station) {
  return fmt::format("{}{}", kPairNodePrefix, station);
}

/// The file name of the summary `node` writes into the run directory when it stops
/// ("<node>.json": plant.json, coordinator.json, sa-2.json).
inline std::string SummaryFileName(std::string_view node) { return fmt::format("{}.json", node); }

}  // namespace dofc::transport
