#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace dofc::nodes {

/// Exit statuses of every `dofc` subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;       ///< A computation failed.
inline constexpr int kExitBadInput = 2;      ///< Usage, file or model error (message on stderr).
inline constexpr int kExitNotCertified = 3;  ///< The stability certificate (continuous or
                                             ///< sampled) failed; nothing was started.
inline constexpr int kExitInterlocked = 4;   ///< The plant interlock tripped or the plant diverged.
inline constexpr int kExitSigint = 130;      ///< Interrupted by SIGINT (outputs written so far).
inline constexpr int kExitSigterm = 143;     ///< Interrupted by SIGTERM (outputs written so far).

/// Adds `design`, `place` and `model` to `app`. Each sets `run` to its action when selected.
void AddDesignCommands(CLI::App& app, std::function<int()>& run);

}  // namespace dofc::nodes
