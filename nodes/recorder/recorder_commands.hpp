#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace dofc::recorder {

/// Registers `dofc record` and `dofc bag info|play|export|recover`; the chosen one is stored
/// in `run`. A file that is not MCAP or is corrupt becomes a model::InputError (exit 2, one
/// line naming file and offset).
void AddRecorderCommands(CLI::App& app, std::function<int()>& run);

}  // namespace dofc::recorder
