#pragma once

#include <string_view>

namespace dofc::transport {

/// The dofc topic names, defined once (DESIGN.md §5). Runs are isolated by domain id or
/// partition, never by renaming. Header-only and free of DDS, so that the scenario layer, the
/// security documents and the recording tools use the same names as the nodes.
/// Plant -> the pair at each station: its collocated sensor sample, once per step.
inline constexpr char kSensorTopic[] = "dofc/sensor";
/// Pair -> its peers: the measurement each peer's gain row needs.
inline constexpr char kMeasurementTopic[] = "dofc/measurement";
/// Pair -> plant: the actuator command of its station for a step.
inline constexpr char kCommandTopic[] = "dofc/command";
/// Coordinator -> pairs: each station's row of the gain matrices, per gain epoch.
inline constexpr char kGainTopic[] = "dofc/gain";
/// Every node -> the others and the launcher: state, step, the plant's live progress.
inline constexpr char kStatusTopic[] = "dofc/status";
/// Plant -> recorder and analysis: the modal state, energy and applied forces of each step.
inline constexpr char kPlantStateTopic[] = "dofc/plant_state";

/// Every dofc topic, in the order above: for the places that enumerate them (the recording's
/// topic check, the DDS Security grants).
inline constexpr const char* kAllTopics[] = {kSensorTopic, kMeasurementTopic, kCommandTopic,
                                             kGainTopic,   kStatusTopic,      kPlantStateTopic};

/// The prefix every topic name above starts with: DDS Security's governance matches all of
/// them with the topic expression "<prefix>*".
inline constexpr char kTopicPrefix[] = "dofc/";

static_assert(
    [] {
      for (const char* t : kAllTopics) {
        if (!std::string_view(t).starts_with(kTopicPrefix)) return false;
      }
      return true;
    }(),
    "every dofc topic name starts with kTopicPrefix");

}  // namespace dofc::transport
