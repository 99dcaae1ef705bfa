#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace dofc::nodes {

/// Adds `testbed run`, `simulate`, `plant`, `sa` and `coordinator` to `app`.
void AddTestbedCommands(CLI::App& app, std::function<int()>& run);

}  // namespace dofc::nodes
