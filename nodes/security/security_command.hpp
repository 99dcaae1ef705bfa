#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace dofc::nodes {

/// Adds `dofc security init DIR` to `app`; `run` is set to the chosen action.
void AddSecurityCommands(CLI::App& app, std::function<int()>& run);

}  // namespace dofc::nodes
