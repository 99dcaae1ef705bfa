#pragma once

#include <Eigen/Core>
#include <vector>

#include "transport/fault_plan.hpp"

namespace dofc::scenario {

/// Per-term loop delays [steps] implied by the constant delays of `plan` in lockstep, for pairs
/// at `stations`: D(i, j) = sensor(j) + measurement(j -> i) + command(i) and D(i, i) =
/// sensor(i) + command(i), each link's delay being the sum of its rules', in whole periods
/// (rounded up, as the injector does).
/// @throws model::InputError if a rule does more than delay for the whole run (loss, jitter,
///   duplication, reordering, a time window) or a partition exists, unless `ignore_random`
///   (then only the constant delays count: the sweep's lossless prediction).
Eigen::MatrixXi LoopDelays(const transport::FaultPlan& plan, const std::vector<int>& stations,
                           bool ignore_random = false);

}  // namespace dofc::scenario
