#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace dofc::nodes {

/// `dofc plot FILE.mcap [--out DIR]`: the report's figures from any recording — energy, modal
/// responses, forces (dofc/plant_state), sample→command latency and command age
/// (dofc/command: publish time minus the plant's sample time; step minus sample_step), gain
/// epochs (dofc/gain) — as DIR/plot.html (default: beside the file). Topics missing from the
/// file leave their figures empty and are named in the page.
/// @throws model::InputError / record::RecordError for a bad file (via `dofc bag export`).
int RunPlot(const std::string& file, const std::string& out_dir);

void AddPlotCommand(CLI::App& app, std::function<int()>& run);

}  // namespace dofc::nodes
