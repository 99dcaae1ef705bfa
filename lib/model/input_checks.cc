#include "model/input_checks.hpp"

#include <fmt/format.h>

#include <cmath>
#include <string_view>

#include "model/input_error.hpp"

namespace dofc::model {
namespace {

[[noreturn]] void Refuse(const Origin& o, double value, std::string_view expected,
                         std::string_view hint = "") {
  throw InputError(fmt::format("{}: {} = {}: expected {}{}{}", o.where, o.field, value, expected,
                               hint.empty() ? "" : "; ", hint));
}

}  // namespace

double CheckRateHz(double rate_hz, const Origin& origin) {
  if (!(std::isfinite(rate_hz) && rate_hz > 0.0 && rate_hz <= kMaxRateHz)) {
    Refuse(origin, rate_hz, fmt::format("a finite loop rate in (0, {}] Hz", kMaxRateHz));
  }
  return rate_hz;
}

double CheckDurationS(double duration_s, const Origin& origin) {
  if (!(std::isfinite(duration_s) && duration_s > 0.0)) {
    Refuse(origin, duration_s, "a finite run duration > 0 s");
  }
  return duration_s;
}

int64_t CheckRunSteps(double rate_hz, double duration_s, const Origin& origin) {
  // In double first: the product of two checked values may still exceed any integer.
  const double steps = std::round(duration_s * rate_hz);
  if (!(steps >= 1.0 && steps <= static_cast<double>(kMaxRunSteps))) {
    throw InputError(fmt::format(
        "{}: {}: duration {} s at {} Hz is {:.6g} steps, expected 1 to {} steps; {}", origin.where,
        origin.field, duration_s, rate_hz, steps, kMaxRunSteps,
        steps < 1.0 ? "run for at least one period" : "shorten the run or lower the rate"));
  }
  return static_cast<int64_t>(steps);
}

double CheckNonNegative(double value, const Origin& origin, const char* unit, double max,
                        bool strict) {
  const bool sign_ok = strict ? value > 0.0 : value >= 0.0;
  if (!(std::isfinite(value) && sign_ok && value <= max)) {
    const std::string in_unit = *unit != '\0' ? fmt::format(" {}", unit) : "";
    Refuse(origin, value,
           std::isfinite(max) && max < 1e300
               ? fmt::format("a finite value in {}0, {}]{}", strict ? "(" : "[", max, in_unit)
               : fmt::format("a finite value {} 0{}", strict ? ">" : ">=", in_unit));
  }
  return value;
}

double CheckPairMassKg(double mass_kg, double structure_mass_kg, const Origin& origin) {
  CheckNonNegative(mass_kg, origin, "kg");
  if (structure_mass_kg > 0.0 && mass_kg > kMaxPairMassRatio * structure_mass_kg) {
    Refuse(origin, mass_kg,
           fmt::format("at most {} x the structure's total mass {} kg", kMaxPairMassRatio,
                       structure_mass_kg),
           "an S/A pair heavier than that is a unit mistake; give the pair mass in kg");
  }
  return mass_kg;
}

double CheckDelayMs(double delay_ms, double duration_s, const Origin& origin) {
  CheckNonNegative(delay_ms, origin, "ms");
  if (delay_ms > duration_s * 1e3) {
    Refuse(origin, delay_ms,
           fmt::format("a delay no longer than the run ({} ms)", duration_s * 1e3),
           "a delay longer than the run delivers nothing; use loss: 1 to cut a link");
  }
  return delay_ms;
}

double CheckRunTimeS(double time_s, const Origin& origin) {
  return CheckNonNegative(time_s, origin, "s");
}

}  // namespace dofc::model
