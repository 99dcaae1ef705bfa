#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "design/designer.hpp"
#include "design/sampled_certificate.hpp"
#include "design/sampled_data.hpp"

namespace dofc::design {

/// The design as one JSON object (the `dofc design --json` contract of DESIGN.md section 5):
/// `stations`, `frequencies` (open loop, rad/s, ascending), `rate_gain`, `displacement_gain`
/// (n x n), `closed_loop` ([{damping_ratio, frequency, real_part, imag_part, real}] ascending by
/// frequency), `controllability` (per mode), `location_index` (J), `stable`, and more:
/// `certificate`, `open_loop`, `modal`, `placements`, `theta`, `timing_s`.
/// With `sampled` (the loop rate is known): `certificate.sampled` {rate_hz, spectral_radius,
/// stable, delay_steps, worst_mode, fixes}, and `stable` / `certificate.stable` are true only
/// when the sampled loop is stable too; without it `certificate.sampled` is null.
nlohmann::json DesignToJson(const DesignProblem& problem, const DesignResult& result,
                            const SampledCertificate* sampled = nullptr);

/// A readable multi-line report of the same content.
std::string DesignToText(const DesignProblem& problem, const DesignResult& result,
                         const SampledCertificate* sampled = nullptr);

/// The delay margin of the designed loop sampled at `rate_hz` (plant with the problem's pair
/// masses, sensor lag and uncompensated actuator), searching up to `max_delay_steps` periods.
DelayMargin DelayMarginOf(const DesignProblem& problem, const DesignResult& result,
                          double rate_hz, int max_delay_steps);
/// `delay_margin` JSON: rate_hz, max_stable_delay_steps, max_stable_delay_s, beyond_search,
/// searched_delay_steps, first_unstable {mode, frequency, share, pole_frequency, delay_steps,
/// delay_s, spectral_radius} (null if none), curve [{delay_steps, delay_s, spectral_radius,
/// stable, modes [{mode, damping_ratio, frequency}], unstable_mode (as first_unstable, null
/// where stable)}].
nlohmann::json DelayMarginToJson(const DelayMargin& margin);
std::string DelayMarginToText(const DelayMargin& margin);

}  // namespace dofc::design
