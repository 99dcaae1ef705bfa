#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "testbed/launcher.hpp"
#include "transport/node_names.hpp"

namespace dofc::nodes {

/// `dofc testbed sweep`: the scenario run over a grid of added delay x loss on the links the
/// selectors pick (default: the actuator commands, `to: plant`), one testbed run per point.
struct SweepOptions {
  LauncherOptions base;       ///< Scenario, mode, rate, duration, watchdog, self; out = root.
  std::string delay = "0";    ///< "a:b:step" with unit ms or s ("0:40ms:5ms"), or one value.
  std::string loss = "0";     ///< "a:b:step" probabilities, or one value.
  std::string from;           ///< Rule selectors of the swept rule. Default: any publisher ...
  std::string to = transport::kPlantNode;  ///< ... to the plant ...
  std::string topic;          ///< ... on any topic.
};

/// Parses "a:b:step" (inclusive of b within 1e-9 of a step) or a single value; `unit_ms`: the
/// values carry an optional unit "ms" or "s" and are returned in ms.
/// @throws model::InputError "sweep: --delay '0:40:-5': step must be > 0".
std::vector<double> ParseSweepRange(const std::string& text, const std::string& flag,
                                    bool unit_ms);

/// sweep.html from sweep.json's content: damping versus delay per loss (and versus loss per
/// delay with several losses), predicted lines and measured open markers per mode, the first
/// swept delay whose sampled loop is unstable marked (the predicted delay margin).
std::string SweepHtml(const nlohmann::json& sweep, const std::vector<double>& delays_ms,
                      const std::vector<double>& losses);

/// Runs every point, writes sweep.json and sweep.csv into base.out_dir and prints the table:
/// per point and mode, predicted damping (constant delays; loss is not in the prediction)
/// against measured. Returns 0 when every run completed.
int RunSweep(const SweepOptions& options);

}  // namespace dofc::nodes
