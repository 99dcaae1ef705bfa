#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <string>

namespace dofc::transport {

/// The names of the testbed's nodes, defined once: they name NodeStatus samples, log and JSON
/// files (`sa-2.log`, `plant.json`), fault-plan links ("plant->sa-2"), crash rules and DDS
/// Security identities. Header-only (fmt), so the scenario layer may use it without DDS.
inline constexpr char kPlantNode[] = "plant";
inline constexpr char kCoordinatorNode[] = "coordinator";
inline constexpr char kRecorderNode[] = "recorder";
inline constexpr char kPairNodePrefix[] = "sa-";

/// The node name of the pair at `station` ("sa-<station>").
template <class Station>
std::string PairNodeName(Station station) {
  return fmt::format("{}{}", kPairNodePrefix, station);
}

}  // namespace dofc::transport
