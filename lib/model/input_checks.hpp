#pragma once

#include <cstdint>
#include <string>

namespace dofc::model {

/// Where a number came from, for messages: `where` is "file:line" for a scenario entry or
/// "Command line" for a flag; `field` is the entry or flag ("run.rate_hz", "--rate").
/// Every check below throws InputError "{where}: {field} = {value}: expected {what}; {hint}",
/// so the scenario loader and the command-line flags refuse the same values with the same words.
struct Origin {
  std::string where;
  std::string field;
};

/// Highest loop rate of a run [Hz].
inline constexpr double kMaxRateHz = 100000.0;
/// Most steps of a run (duration x rate).
inline constexpr int64_t kMaxRunSteps = 10'000'000;
/// Largest S/A pair mass relative to the structure's total mass: beyond it the pair is not an
/// attachment but a unit mistake (and the modal states of the loop underflow to subnormals).
inline constexpr double kMaxPairMassRatio = 1e3;
/// Largest first-order lag or actuator bandwidth [1/s]: a time constant below 1 ns is no lag.
inline constexpr double kMaxBandwidthPerS = 1e9;
/// Smallest Pareto tail index of a jitter: below 1 the mean delay is infinite.
inline constexpr double kMinParetoShape = 1.0;

/// A loop rate [Hz]: finite, 0 < rate_hz <= kMaxRateHz. @returns rate_hz.
/// @throws InputError otherwise.
double CheckRateHz(double rate_hz, const Origin& origin);

/// A run duration [s]: finite and > 0. @returns duration_s. @throws InputError otherwise.
double CheckDurationS(double duration_s, const Origin& origin);

/// The number of steps of a run of `duration_s` at `rate_hz` (both already checked):
/// round(duration_s * rate_hz), which must be in 1..kMaxRunSteps.
/// @throws InputError naming both values and the step count otherwise.
int64_t CheckRunSteps(double rate_hz, double duration_s, const Origin& origin);

/// A value that must be finite and >= 0 (`strict`: > 0) and at most `max`, in `unit` (for the
/// message, e.g. "kg", "1/s", "" for a ratio). @returns value. @throws InputError otherwise.
double CheckNonNegative(double value, const Origin& origin, const char* unit,
                        double max = 1.7976931348623157e308, bool strict = false);

/// The lumped mass of each S/A pair [kg] (Thm 2.5): finite, >= 0 and at most
/// kMaxPairMassRatio x `structure_mass_kg` (the trace of M; <= 0: not known, not compared).
/// @throws InputError otherwise.
double CheckPairMassKg(double mass_kg, double structure_mass_kg, const Origin& origin);

/// A network delay [ms] of a run lasting `duration_s`: finite, >= 0 and not longer than the
/// run ("a delay longer than the run delivers nothing; use loss").
/// @throws InputError otherwise.
double CheckDelayMs(double delay_ms, double duration_s, const Origin& origin);

/// A point in run time [s] (a window's start or end, a crash): finite and >= 0.
/// @throws InputError otherwise.
double CheckRunTimeS(double time_s, const Origin& origin);

}  // namespace dofc::model
