#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace dofc::transport {

/// The environment variable that hands a plain run's key to its nodes (`dofc testbed run` sets
/// it for every process it spawns; see RunMembership).
inline constexpr const char* kRunKeyVariable = "DOFC_RUN_KEY";

/// Length of a run key [hex digits]: 128 bits.
inline constexpr size_t kRunKeyHexDigits = 32;

/// Prefix of the USER_DATA QoS of every writer of a participant with a run key: the writer's
/// user data is kRunKeyUserDataPrefix followed by the key's 32 hex digits.
inline constexpr std::string_view kRunKeyUserDataPrefix = "dofc-run-key:";

/// A fresh run key: 128 bits from /dev/urandom (std::random_device) as 32
/// lower-case hex digits. @throws std::runtime_error if the random device fails.
std::string NewRunKey();

/// Whether `key` is a run key: exactly kRunKeyHexDigits hex digits (either case).
bool IsRunKey(std::string_view key) noexcept;

/// The USER_DATA bytes a writer of a participant with run key `key` carries.
std::string RunKeyUserData(std::string_view key);

/// The run key in kRunKeyVariable, in lower case; nullopt if the variable is unset or empty.
/// @throws std::invalid_argument naming the variable, its length and what is expected if it is
///   set but not a run key.
std::optional<std::string> RunKeyFromEnvironment();

}  // namespace dofc::transport
