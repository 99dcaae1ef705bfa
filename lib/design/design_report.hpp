#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "design/designer.hpp"

namespace dofc::design {

/// The design as one JSON object (the `dofc design --json` contract of DESIGN.md section 5):
/// `stations`, `frequencies` (open loop, rad/s, ascending), `rate_gain`, `displacement_gain`
/// (n x n), `closed_loop` ([{damping_ratio, frequency, real_part, imag_part, real}] ascending by
/// frequency), `controllability` (per mode), `location_index` (J), `stable`, and more:
/// `certificate`, `open_loop`, `modal`, `placements`, `theta`, `timing_s`.
nlohmann::json DesignToJson(const DesignProblem& problem, const DesignResult& result);

/// A readable multi-line report of the same content.
std::string DesignToText(const DesignProblem& problem, const DesignResult& result);

}  // namespace dofc::design
